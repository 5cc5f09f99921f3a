/* Typed messages of the filtercam protocol: C structs, pack/unpack and metadata, all generated from messages.def.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_MESSAGES_H
#define FCPROTO_MESSAGES_H

#include "fcproto/frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One struct per message: fcp_<name>_msg_t with the fields of messages.def in order (host byte order).
 * A message without fields has a single placeholder member `unused_`. */
#define FCP_F(ctype, fname, unit, lo, hi, doc)        ctype fname;
#define FCP_A(ctype, fname, count, unit, lo, hi, doc) ctype fname[count];
#define FCP_NOFIELDS                                  uint8_t unused_;
#define FCP_MSG(id, NAME, name, dir, accept, reply, timeout, doc, fields)                                              \
    typedef struct fcp_##name##_msg {                                                                                  \
        fields                                                                                                         \
    } fcp_##name##_msg_t;
#include "fcproto/messages.def"
#undef FCP_MSG

/** Any message: id selects the union member (the member is named like the message in lower case). */
typedef struct fcp_msg {
    uint8_t id;   /**< FCP_MSG_* */
    uint16_t seq; /**< request: host sequence; response: the request's seq; event: device event counter */
    union {
#define FCP_MSG(id, NAME, name, dir, accept, reply, timeout, doc, fields) fcp_##name##_msg_t name;
#include "fcproto/messages.def"
#undef FCP_MSG
    } u;
} fcp_msg_t;
#undef FCP_F
#undef FCP_A
#undef FCP_NOFIELDS

/** Wire types of fields. */
typedef enum fcp_type { FCP_T_U8, FCP_T_I8, FCP_T_U16, FCP_T_I16, FCP_T_U32, FCP_T_I32, FCP_T_U64 } fcp_type_t;

/** Field metadata (one per FCP_F / FCP_A row). */
typedef struct fcp_field_info {
    const char *name;
    const char *ctype; /**< "uint16_t" ... */
    const char *unit;
    const char *doc;
    uint8_t type;  /**< fcp_type_t */
    uint8_t count; /**< 1 for scalars, else array length */
    uint8_t size;  /**< bytes of one element (wire offset: fcp_field_offset) */
    int64_t min;   /**< inclusive range of each element */
    uint64_t max;
} fcp_field_info_t;

/** Message metadata (one per FCP_MSG row). */
typedef struct fcp_msg_info {
    uint8_t id;
    uint8_t dir;         /**< fcp_dir_t */
    uint8_t accept;      /**< state bit mask (FCP_SB_*), requests only */
    uint8_t reply;       /**< id of the success response, requests only (FCP_MSG_NONE otherwise) */
    uint16_t timeout_ms; /**< longest device processing time, requests only */
    uint8_t payload_len; /**< fixed payload length in bytes */
    uint8_t field_count;
    const char *name;  /**< "CONFIGURE_AXIS" */
    const char *lname; /**< "configure_axis" */
    const char *doc;
    const fcp_field_info_t *fields;
} fcp_msg_info_t;

/** Metadata of message id, or NULL if the id is not in the table. */
const fcp_msg_info_t *fcp_msg_info(uint8_t id);
/** Number of messages in the table. */
size_t fcp_msg_info_count(void);
/** Metadata of the index-th message in table order (NULL if out of range). */
const fcp_msg_info_t *fcp_msg_info_at(size_t index);

/** Zero *m and set its id and seq (a ready-to-fill message). */
void fcp_msg_init(fcp_msg_t *m, uint8_t id, uint16_t seq);

/** Check every field of m against its range and the cross-field rules of PROTOCOL.md.
 *  Returns OK, UNKNOWN_ID or BAD_VALUE (diag: field index and violated limit; diag may be NULL). */
fcp_err_t fcp_msg_check(const fcp_msg_t *m, fcp_diag_t *diag);

/** Pack m's payload little-endian into out (cap bytes) after fcp_msg_check; *len = payload length.
 *  Errors: UNKNOWN_ID, BAD_VALUE, NO_SPACE. */
fcp_err_t fcp_msg_pack(const fcp_msg_t *m, uint8_t *out, size_t cap, size_t *len, fcp_diag_t *diag);

/** Unpack a payload of message `id` into m (m->id = id; m->seq untouched) and check it.
 *  Errors: UNKNOWN_ID, BAD_LENGTH (diag.detail = expected length), BAD_VALUE (diag names the field). */
fcp_err_t fcp_msg_unpack(uint8_t id, const uint8_t *payload, size_t len, fcp_msg_t *m, fcp_diag_t *diag);

/** Pack m and wrap it in a frame (seq = m->seq) into out; *out_len = frame length. */
fcp_err_t fcp_msg_encode(const fcp_msg_t *m, uint8_t *out, size_t cap, size_t *out_len, fcp_diag_t *diag);

/** Turn a decoded frame into a message (id, seq and fields), with the errors of fcp_msg_unpack. */
fcp_err_t fcp_msg_from_frame(const fcp_frame_t *f, fcp_msg_t *m, fcp_diag_t *diag);

/** Decode one whole frame at buf[0] into m: the verdicts of fcp_frame_decode, then of fcp_msg_unpack.
 *  consumed (may be NULL) = frame size whenever the frame itself was valid. */
fcp_err_t fcp_msg_decode(const uint8_t *buf, size_t len, fcp_msg_t *m, size_t *consumed, fcp_diag_t *diag);

/** Byte offset of field `field` (index into mi->fields) in the payload of message mi. */
size_t fcp_field_offset(const fcp_msg_info_t *mi, unsigned field);
/** Read element `elem` of field `field` of message mi from a packed payload of mi->payload_len bytes
 *  (little-endian); signed types are sign-extended, so cast the result to int64_t when the type is signed.
 *  Returns 0 for an out-of-range field or element. */
uint64_t fcp_field_get(const uint8_t *payload, const fcp_msg_info_t *mi, unsigned field, unsigned elem);
/** Write element `elem` of field `field` into a packed payload (value truncated to the field size);
 *  out-of-range field or element: no effect. */
void fcp_field_set(uint8_t *payload, const fcp_msg_info_t *mi, unsigned field, unsigned elem, uint64_t value);
/** True for FCP_T_I8, FCP_T_I16, FCP_T_I32. */
bool fcp_type_signed(uint8_t type);

#ifdef __cplusplus
}
#endif
#endif
