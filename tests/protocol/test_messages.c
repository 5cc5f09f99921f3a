/* Message table and pack/unpack: metadata consistency, round trips of every message, every field's range.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fill.h"

static void test_metadata(void)
{
    EXPECT(fcp_msg_info_count() > 30);
    for (size_t i = 0; i < fcp_msg_info_count(); i++) {
        const fcp_msg_info_t *mi = fcp_msg_info_at(i);
        EXPECT(fcp_msg_info(mi->id) == mi);
        size_t len = 0;
        for (unsigned k = 0; k < mi->field_count; k++) {
            const fcp_field_info_t *f = &mi->fields[k];
            EXPECT(f->size == 1 || f->size == 2 || f->size == 4 || f->size == 8);
            EXPECT(f->count >= 1 && f->count <= FCP_MAX_AXES);
            EXPECT(fcp_field_offset(mi, k) == len);
            EXPECT(fcp_type_signed(f->type) ? f->min < 0 || f->min == 0 : f->min >= 0);
            len += (size_t)f->size * f->count;
            for (unsigned j = 0; j < k; j++) {
                EXPECT(strcmp(mi->fields[j].name, f->name) != 0);
            }
        }
        EXPECT(mi->fields[mi->field_count].name == NULL);
        EXPECT_EQ(mi->payload_len, len);
        EXPECT(len <= FCP_MAX_PAYLOAD);
        fcp_dir_t want = mi->id < 0x40 ? FCP_DIR_REQUEST : mi->id < 0x80 ? FCP_DIR_RESPONSE : FCP_DIR_EVENT;
        EXPECT_EQ(mi->dir, want);
        if (mi->dir == FCP_DIR_REQUEST) {
            const fcp_msg_info_t *r = fcp_msg_info(mi->reply);
            EXPECT(r != NULL && r->dir == FCP_DIR_RESPONSE);
            EXPECT(mi->accept != 0 && mi->timeout_ms > 0);
            EXPECT(mi->accept & FCP_SB_IDLE || mi->id == FCP_MSG_CLEAR_FAULT);
        } else {
            EXPECT(mi->reply == FCP_MSG_NONE && mi->accept == 0 && mi->timeout_ms == 0);
        }
    }
    EXPECT(fcp_msg_info(0x00) == NULL && fcp_msg_info(0x3F) == NULL && fcp_msg_info(0xFF) == NULL);
}

static void test_round_trips(void)
{
    uint64_t rng = 42;
    for (size_t i = 0; i < fcp_msg_info_count(); i++) {
        const fcp_msg_info_t *mi = fcp_msg_info_at(i);
        for (int rep = 0; rep < 50; rep++) {
            uint8_t payload[FCP_MAX_PAYLOAD], again[FCP_MAX_PAYLOAD], frame[FCP_MAX_FRAME];
            fcp_msg_t m, back;
            EXPECT(fcp_fill_random_valid(mi, &rng, payload, &m));
            m.seq = (uint16_t)fcp_fill_rand(&rng);
            size_t n = 0, fn = 0, used = 0;
            EXPECT_ERR(fcp_msg_pack(&m, again, sizeof again, &n, NULL), FCP_ERR_OK);
            EXPECT_EQ(n, mi->payload_len);
            EXPECT(memcmp(payload, again, n) == 0); /* generic field_set layout == struct packer layout */
            EXPECT_ERR(fcp_msg_encode(&m, frame, sizeof frame, &fn, NULL), FCP_ERR_OK);
            EXPECT_EQ(fn, n + FCP_OVERHEAD);
            EXPECT_ERR(fcp_msg_decode(frame, fn, &back, &used, NULL), FCP_ERR_OK);
            EXPECT_EQ(used, fn);
            EXPECT_EQ(back.id, m.id);
            EXPECT_EQ(back.seq, m.seq);
            EXPECT(memcmp(&back.u, &m.u, sizeof m.u) == 0);
            if (n > 0) {
                EXPECT_ERR(fcp_msg_pack(&m, again, n - 1, &n, NULL), FCP_ERR_NO_SPACE);
            }
        }
    }
}

/* Each field just outside its range is rejected on decode, naming that field and the violated limit. */
static void test_ranges(void)
{
    uint64_t rng = 7;
    for (size_t i = 0; i < fcp_msg_info_count(); i++) {
        const fcp_msg_info_t *mi = fcp_msg_info_at(i);
        uint8_t base[FCP_MAX_PAYLOAD], p[FCP_MAX_PAYLOAD];
        fcp_msg_t m;
        EXPECT(fcp_fill_random_valid(mi, &rng, base, &m));
        for (unsigned k = 0; k < mi->field_count; k++) {
            const fcp_field_info_t *f = &mi->fields[k];
            unsigned bits = 8u * f->size;
            int64_t tmin = fcp_type_signed(f->type) ? -(int64_t)(((uint64_t)1 << (bits - 1))) : 0;
            uint64_t tmax =
                bits == 64 ? UINT64_MAX
                           : (fcp_type_signed(f->type) ? ((uint64_t)1 << (bits - 1)) - 1u : ((uint64_t)1 << bits) - 1u);
            fcp_diag_t d;
            if (f->min > tmin) {
                memcpy(p, base, mi->payload_len);
                fcp_field_set(p, mi, k, f->count - 1u, (uint64_t)(f->min - 1));
                EXPECT_ERR(fcp_msg_unpack(mi->id, p, mi->payload_len, &m, &d), FCP_ERR_BAD_VALUE);
                EXPECT_EQ(d.field, k);
                EXPECT_EQ(d.detail, (int32_t)f->min);
            }
            if (f->max < tmax) {
                memcpy(p, base, mi->payload_len);
                fcp_field_set(p, mi, k, 0, f->max + 1u);
                EXPECT_ERR(fcp_msg_unpack(mi->id, p, mi->payload_len, &m, &d), FCP_ERR_BAD_VALUE);
                EXPECT_EQ(d.field, k);
                EXPECT_EQ(d.detail, (int32_t)f->max);
            }
            EXPECT(fcp_field_get(base, mi, k, f->count) == 0); /* out-of-range element reads as 0 */
        }
        fcp_diag_t d;
        EXPECT_ERR(fcp_msg_unpack(mi->id, base, mi->payload_len + 1u, &m, &d), FCP_ERR_BAD_LENGTH);
        EXPECT_EQ(d.detail, mi->payload_len);
    }
}

static void test_cross_field(void)
{
    fcp_msg_t m;
    fcp_diag_t d;
    fcp_msg_init(&m, FCP_MSG_CONFIGURE_AXIS, 0);
    m.u.configure_axis = (fcp_configure_axis_msg_t){0, 0, 80000, 0, 0, 1, 1, 10, 5, 0, 0, 0, 0};
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_BAD_VALUE); /* travel_max == travel_min */
    EXPECT(strcmp(fcp_msg_info(m.id)->fields[d.field].name, "travel_max_um") == 0);
    m.u.configure_axis.travel_max_um = 300000;
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_OK);
    m.u.configure_axis.home_slow_um_s = 11;
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_BAD_VALUE);
    EXPECT(strcmp(fcp_msg_info(m.id)->fields[d.field].name, "home_slow_um_s") == 0);
    EXPECT_EQ(d.detail, 10);

    fcp_msg_init(&m, FCP_MSG_MOVE, 0);
    m.u.move.axis_mask = 1;
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_OK);
    m.u.move.trigger_count = 2; /* trigger fields without the trigger flag */
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_BAD_VALUE);
    EXPECT(strcmp(fcp_msg_info(m.id)->fields[d.field].name, "trigger_count") == 0);
    m.u.move.flags = FCP_MOVE_FLAG_TRIGGER;
    m.u.move.trigger_width_us = 100;
    m.u.move.trigger_interval_us = 100; /* must exceed the width for a burst */
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_BAD_VALUE);
    EXPECT(strcmp(fcp_msg_info(m.id)->fields[d.field].name, "trigger_interval_us") == 0);
    m.u.move.trigger_interval_us = 101;
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_OK);

    fcp_msg_init(&m, FCP_MSG_TRIGGER_FIRED, 0);
    m.u.trigger_fired.count = 2;
    m.u.trigger_fired.index = 2;
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_BAD_VALUE);
    fcp_msg_init(&m, 0x3F, 0);
    EXPECT_ERR(fcp_msg_check(&m, &d), FCP_ERR_UNKNOWN_ID);
}

int main(void)
{
    test_metadata();
    test_round_trips();
    test_ranges();
    test_cross_field();
    TEST_DONE();
}
