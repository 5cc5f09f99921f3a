/* libFuzzer harness: the message unpacker on any id and payload (first byte = id); accepted payloads must pack
 * back to the same bytes and read the same through the generic field accessors.
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>
#include <string.h>

#include "fcproto/fcproto.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) {
        return 0;
    }
    uint8_t id = data[0];
    const uint8_t *payload = data + 1;
    size_t len = size - 1;
    fcp_msg_t m;
    fcp_diag_t d;
    m.seq = 0;
    fcp_err_t e = fcp_msg_unpack(id, payload, len, &m, &d);
    const fcp_msg_info_t *mi = fcp_msg_info(id);
    if ((mi == NULL) != (e == FCP_ERR_UNKNOWN_ID)) {
        abort();
    }
    if (e != FCP_ERR_OK) {
        if (e == FCP_ERR_BAD_VALUE && d.field >= mi->field_count) {
            abort();
        }
        return 0;
    }
    uint8_t out[FCP_MAX_PAYLOAD];
    size_t n = 0;
    if (fcp_msg_pack(&m, out, sizeof out, &n, NULL) != FCP_ERR_OK || n != len || memcmp(out, payload, n)) {
        abort();
    }
    for (unsigned i = 0; i < mi->field_count; i++) {
        for (unsigned k = 0; k < mi->fields[i].count; k++) {
            if (fcp_field_get(payload, mi, i, k) != fcp_field_get(out, mi, i, k)) {
                abort();
            }
        }
    }
    fcp_msg_t f;
    uint8_t frame[FCP_MAX_FRAME];
    if (fcp_msg_encode(&m, frame, sizeof frame, &n, NULL) != FCP_ERR_OK) {
        abort();
    }
    if (fcp_msg_decode(frame, n, &f, NULL, NULL) != FCP_ERR_OK || memcmp(&f.u, &m.u, sizeof m.u) != 0) {
        abort();
    }
    return 0;
}
