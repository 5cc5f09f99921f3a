/* Persistent configuration: first-boot defaults, CONFIG_READ/WRITE rules, save and reload, a power cut at every
 * programmed byte and during every erase always leaves the old or the new configuration, alternation of slots,
 * corrupt records, records from older/newer firmware (missing, unknown keys, newer layout), field indices.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fwcore/config_fields.h"
#include "fwcore/store.h"
#include "tdev.h"

#define HZ 96000000u

static uint8_t cfg_write(struct tdev *d, uint16_t key, int32_t value, fcp_msg_t *rsp)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_CONFIG_WRITE, 0);
    req.u.config_write.key = key;
    req.u.config_write.value = value;
    return tdev_request(d, &req, rsp);
}

static uint8_t cfg_read(struct tdev *d, uint16_t key, fcp_msg_t *rsp)
{
    fcp_msg_t req;
    fcp_msg_init(&req, FCP_MSG_CONFIG_READ, 0);
    req.u.config_read.key = key;
    return tdev_request(d, &req, rsp);
}

static bool same_config(const struct fw_config *a, const struct fw_config *b)
{
    if (a->configured != b->configured || memcmp(a->dev, b->dev, sizeof a->dev) != 0) {
        return false;
    }
    for (unsigned i = 0; i < HAL_MAX_AXES; i++) {
        if ((a->configured & (1u << i)) && memcmp(&a->axis[i], &b->axis[i], sizeof a->axis[i]) != 0) {
            return false;
        }
    }
    return true;
}

static void test_field_indices(void)
{
    const fcp_msg_info_t *ca = fcp_msg_info(FCP_MSG_CONFIGURE_AXIS), *mv = fcp_msg_info(FCP_MSG_MOVE);
    const fcp_msg_info_t *tr = fcp_msg_info(FCP_MSG_TRIGGER);
    EXPECT(strcmp(ca->fields[CA_AXIS].name, "axis") == 0);
    EXPECT(strcmp(ca->fields[CA_FLAGS].name, "flags") == 0);
    EXPECT(strcmp(ca->fields[CA_STEPS_PER_MM].name, "steps_per_mm_milli") == 0);
    EXPECT(strcmp(ca->fields[CA_TRAVEL_MIN].name, "travel_min_um") == 0);
    EXPECT(strcmp(ca->fields[CA_TRAVEL_MAX].name, "travel_max_um") == 0);
    EXPECT(strcmp(ca->fields[CA_MAX_VELOCITY].name, "max_velocity_um_s") == 0);
    EXPECT(strcmp(ca->fields[CA_MAX_ACCEL].name, "max_accel_um_s2") == 0);
    EXPECT(strcmp(ca->fields[CA_HOME_FAST].name, "home_fast_um_s") == 0);
    EXPECT(strcmp(ca->fields[CA_HOME_SLOW].name, "home_slow_um_s") == 0);
    EXPECT(strcmp(ca->fields[CA_HOME_BACKOFF].name, "home_backoff_um") == 0);
    EXPECT(strcmp(ca->fields[CA_HOME_POSITION].name, "home_position_um") == 0);
    EXPECT(strcmp(ca->fields[CA_BACKLASH].name, "backlash_um") == 0);
    EXPECT(strcmp(ca->fields[CA_SETTLE].name, "settle_us") == 0);
    EXPECT_EQ(ca->field_count, FW_AXIS_KEYS + 1);
    EXPECT(strcmp(mv->fields[MV_AXIS_MASK].name, "axis_mask") == 0);
    EXPECT(strcmp(mv->fields[MV_FLAGS].name, "flags") == 0);
    EXPECT(strcmp(mv->fields[MV_TARGET].name, "target_um") == 0);
    EXPECT(strcmp(mv->fields[MV_MAX_VELOCITY].name, "max_velocity_um_s") == 0);
    EXPECT(strcmp(mv->fields[MV_MAX_ACCEL].name, "max_accel_um_s2") == 0);
    EXPECT(strcmp(mv->fields[MV_TRIGGER_INTERVAL].name, "trigger_interval_us") == 0);
    EXPECT(strcmp(tr->fields[TR_WIDTH].name, "width_us") == 0 &&
           strcmp(tr->fields[TR_INTERVAL].name, "interval_us") == 0);
}

static void test_defaults_and_keys(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    fcp_msg_t rsp;
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    EXPECT_EQ(d->core.sm.fault, FCP_FAULT_NONE);
    EXPECT_EQ(d->core.cfg.configured, 0);
    /* every device key reads its config.def default */
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc)                                                                     \
    EXPECT_EQ(cfg_read(d, key, &rsp), FCP_MSG_CONFIG_VALUE);                                                           \
    EXPECT_EQ(rsp.u.config_value.value, def);
#include "fcproto/config.def"
#undef FCP_CFG
    /* axis keys read 0 until written */
    EXPECT_EQ(cfg_read(d, FCP_CFG_AXIS(2, CA_STEPS_PER_MM), &rsp), FCP_MSG_CONFIG_VALUE);
    EXPECT_EQ(rsp.u.config_value.value, 0);
    EXPECT_EQ(cfg_read(d, 0x0999, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_UNKNOWN_KEY);
    EXPECT_EQ(rsp.u.error.field, 0); /* PROTOCOL.md 6.1: field key, detail the key */
    EXPECT_EQ(rsp.u.error.detail, 0x0999);
    EXPECT_EQ(cfg_write(d, 0x1400 + 1, 0, &rsp), FCP_MSG_ERROR); /* axis 4 does not exist */
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_UNKNOWN_KEY);
    EXPECT_EQ(rsp.u.error.detail, 0x1401);
    EXPECT_EQ(cfg_write(d, FCP_CFG_QUEUE_LOW_MARK, 256, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_BAD_VALUE);
    EXPECT_EQ(rsp.u.error.field, 1);
    EXPECT_EQ(rsp.u.error.detail, 255);
    EXPECT_EQ(cfg_write(d, FCP_CFG_QUEUE_LOW_MARK, 5, &rsp), FCP_MSG_CONFIG_VALUE);
    EXPECT_EQ(rsp.u.config_value.value, 5);
    /* the twelve axis keys written one by one configure the axis exactly like CONFIGURE_AXIS */
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 1);
    for (unsigned f = 1; f <= FW_AXIS_KEYS; f++) {
        /* configured as soon as the keys written so far form a valid axis: after home_slow (the last key whose
           range excludes 0); back-off, home position, backlash and settle may validly be 0 */
        EXPECT_EQ(d->core.cfg.configured & 2u, f > CA_HOME_SLOW ? 2u : 0u);
        EXPECT_EQ(cfg_write(d, FCP_CFG_AXIS(1, f), (int32_t)config_axis_field(&m, f), &rsp), FCP_MSG_CONFIG_VALUE);
        EXPECT_EQ(rsp.u.config_value.value, (int32_t)config_axis_field(&m, f));
    }
    EXPECT_EQ(d->core.cfg.configured, 2);
    EXPECT(memcmp(&d->core.cfg.axis[1], &m, sizeof m) == 0);
    /* a configured axis stays valid: travel_max below travel_min is refused, nothing changes */
    EXPECT_EQ(cfg_write(d, FCP_CFG_AXIS(1, CA_TRAVEL_MAX), -5, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_BAD_VALUE);
    EXPECT_EQ(d->core.cfg.axis[1].travel_max_um, 300000);
    /* device limit: faster than FW_MAX_STEP_RATE at 80 steps/mm (50000 steps/s = 625 mm/s) */
    EXPECT_EQ(cfg_write(d, FCP_CFG_AXIS(1, CA_MAX_VELOCITY), 700000, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_BAD_VALUE);
    EXPECT_EQ(rsp.u.error.detail, 625000);
    tdev_free(d);
}

/* A device with a non-default configuration saved, plus a second, different configuration in RAM. */
static struct tdev *two_configs(struct fw_config *old_cfg, struct fw_config *new_cfg)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    EXPECT_EQ(tdev_configure(d, 0, NULL), FCP_MSG_ACK);
    EXPECT_EQ(cfg_write(d, FCP_CFG_WATCHDOG_DEFAULT_MS, 1500, NULL), FCP_MSG_CONFIG_VALUE);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK);
    *old_cfg = d->core.cfg;
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 2);
    m.backlash_um = 77;
    m.settle_us = 12345;
    EXPECT_EQ(tdev_configure(d, 2, &m), FCP_MSG_ACK);
    EXPECT_EQ(cfg_write(d, FCP_CFG_OUTPUTS_AT_BOOT, 3, NULL), FCP_MSG_CONFIG_VALUE);
    EXPECT_EQ(cfg_write(d, FCP_CFG_AXIS(0, CA_HOME_POSITION), -4242, NULL), FCP_MSG_CONFIG_VALUE);
    *new_cfg = d->core.cfg;
    return d;
}

static void test_save_reload(void)
{
    struct fw_config a, b;
    struct tdev *d = two_configs(&a, &b);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK);
    EXPECT_EQ(d->core.store.current, 1); /* second save went to the other slot */
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT(same_config(&d->core.cfg, &b));
    EXPECT_EQ(d->core.sm.watchdog_ms, 1500);                          /* WATCHDOG_DEFAULT_MS applied at boot */
    EXPECT(d->hal.out[HAL_OUT_AUX0] && d->hal.out[HAL_OUT_AUX0 + 1]); /* OUTPUTS_AT_BOOT */
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_UNHOMED);
    /* a third save goes back to slot 0 and still wins (larger seq) */
    EXPECT_EQ(cfg_write(d, FCP_CFG_QUEUE_LOW_MARK, 9, NULL), FCP_MSG_CONFIG_VALUE);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK);
    EXPECT_EQ(d->core.store.current, 0);
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT_EQ(d->core.cfg.dev[FW_DK_QUEUE_LOW_MARK], 9);
    tdev_free(d);
}

/* A board without persistent storage refuses CONFIG_SAVE (NOT_SUPPORTED, detail = the capability) instead of
 * acknowledging a save that a power cycle would lose; the RAM configuration stays in effect. */
static void test_save_unsupported(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    d->hal.ops.flags &= ~HAL_FLAG_PERSISTENT;
    EXPECT_EQ(tdev_configure(d, 0, NULL), FCP_MSG_ACK);
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_CONFIG_SAVE, 0);
    EXPECT_EQ(tdev_request(d, &req, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_NOT_SUPPORTED);
    EXPECT_EQ(rsp.u.error.detail, FCP_CAP_PERSISTENT_CONFIG);
    EXPECT_EQ(d->hal.erases, 0);
    EXPECT_EQ(d->core.cfg.configured, 1);
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT_EQ(d->core.cfg.configured, 0);
    tdev_free(d);
}

/* Cut the power after n programmed bytes (n = 0 .. whole record) and during the erase at every 8th byte. */
static void test_power_cut(void)
{
    struct fw_config a, b;
    struct tdev *d = two_configs(&a, &b);
    uint8_t flash_before[HAL_CONFIG_SLOTS][THAL_SLOT_SIZE];
    memcpy(flash_before, d->hal.flash, sizeof flash_before);
    /* how many bytes one save programs */
    uint32_t record = store_encode(&b, 0, d->core.store.buf), padded = (record + 3u) / 4u * 4u;
    int cuts = 0, olds = 0, news = 0;
    for (long n = 0; n <= (long)padded + 1; n++) {
        for (int phase = 0; phase < 2; phase++) { /* 0: cut while programming, 1: cut during the erase */
            if (phase == 1 && (n % 8 != 0 || n > (long)THAL_SLOT_SIZE)) {
                continue;
            }
            memcpy(d->hal.flash, flash_before, sizeof flash_before);
            d->hal.power_off = false;
            EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
            EXPECT(same_config(&d->core.cfg, &a));
            d->core.cfg = b;
            d->hal.cut_after_bytes = phase == 0 ? n : -1;
            d->hal.cut_erase = phase == 1 ? n : -1;
            uint8_t id = tdev_simple(d, FCP_MSG_CONFIG_SAVE);
            bool cut = d->hal.power_off;
            EXPECT(id == (cut ? FCP_MSG_ERROR : FCP_MSG_ACK));
            /* power returns: boot again from whatever the flash holds */
            d->hal.power_off = false;
            d->hal.cut_after_bytes = -1;
            d->hal.cut_erase = -1;
            EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
            bool is_old = same_config(&d->core.cfg, &a), is_new = same_config(&d->core.cfg, &b);
            EXPECT(is_old || is_new);
            EXPECT(!cut || phase == 1 || n < (long)padded ? true : is_new);
            EXPECT_EQ(d->core.sm.fault, FCP_FAULT_NONE); /* an interrupted save is never "corrupt" */
            cuts += cut;
            olds += is_old;
            news += is_new;
        }
    }
    EXPECT(cuts > (int)padded);   /* the cut really happened at every byte */
    EXPECT(olds > 0 && news > 0); /* both outcomes occurred */
    tdev_free(d);
}

/* A cut during the very first save (nothing older to fall back to): defaults, never CONFIG_CORRUPT. */
static void test_first_save_cut(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    struct fw_config defaults = d->core.cfg, wanted;
    EXPECT_EQ(tdev_configure(d, 0, NULL), FCP_MSG_ACK);
    wanted = d->core.cfg;
    uint32_t padded = (store_encode(&wanted, 0, d->core.store.buf) + 3u) / 4u * 4u;
    for (long n = 0; n <= (long)padded; n++) {
        memset(d->hal.flash, 0xFF, sizeof d->hal.flash);
        d->hal.power_off = false;
        EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
        d->core.cfg = wanted;
        d->hal.cut_after_bytes = n;
        (void)tdev_simple(d, FCP_MSG_CONFIG_SAVE);
        d->hal.power_off = false;
        d->hal.cut_after_bytes = -1;
        EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
        EXPECT(same_config(&d->core.cfg, n < (long)padded ? &defaults : &wanted));
        EXPECT_EQ(d->core.sm.fault, FCP_FAULT_NONE);
    }
    tdev_free(d);
}

/* Flip one byte of the only record: defaults and fault CONFIG_CORRUPT. With an older valid record in the other
 * slot: that one, no fault. */
static void test_corrupt(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    EXPECT_EQ(tdev_configure(d, 0, NULL), FCP_MSG_ACK);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK);
    struct fw_config first = d->core.cfg;
    d->hal.flash[0][20] ^= 0x10;
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT_EQ(d->core.cfg.configured, 0);
    EXPECT_EQ(fw_core_state(&d->core), FCP_STATE_FAULT);
    EXPECT_EQ(d->core.sm.fault, FCP_FAULT_CONFIG_CORRUPT);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CLEAR_FAULT), FCP_MSG_ACK);
    d->hal.flash[0][20] ^= 0x10;
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT(same_config(&d->core.cfg, &first));
    EXPECT_EQ(tdev_configure(d, 1, NULL), FCP_MSG_ACK);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK); /* slot 1, newer */
    d->hal.flash[1][30] ^= 0x01;
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT(same_config(&d->core.cfg, &first));
    EXPECT_EQ(d->core.sm.fault, FCP_FAULT_NONE);
    tdev_free(d);
}

/* Write a record by hand into slot 0 (entries as given, layout, seq), then boot. */
static void put_record(struct tdev *d, uint16_t layout, const uint16_t *keys, const int32_t *values, uint16_t n)
{
    uint8_t r[THAL_SLOT_SIZE];
    memset(r, 0xFF, sizeof r);
    uint32_t hdr[3] = {STORE_MAGIC, (uint32_t)layout | ((uint32_t)n << 16), 1};
    memcpy(r, hdr, 12); /* little-endian host */
    for (uint16_t i = 0; i < n; i++) {
        memcpy(r + STORE_HEADER + i * STORE_ENTRY, &keys[i], 2);
        memcpy(r + STORE_HEADER + i * STORE_ENTRY + 2, &values[i], 4);
    }
    uint32_t crc = fcp_crc32_update(fcp_crc32(r, 12), r + STORE_HEADER, (size_t)n * STORE_ENTRY);
    memcpy(r + 12, &crc, 4);
    memset(d->hal.flash, 0xFF, sizeof d->hal.flash);
    memcpy(d->hal.flash[0], r, sizeof r);
}

static void test_versions(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    fcp_configure_axis_msg_t m;
    tdev_axis_defaults(&m, 0);
    uint16_t keys[40];
    int32_t vals[40];
    uint16_t n = 0;
    /* an older firmware: knew only QUEUE_LOW_MARK and an axis; plus a key this firmware has never heard of */
    keys[n] = FCP_CFG_QUEUE_LOW_MARK, vals[n++] = 7;
    keys[n] = 0x0F00, vals[n++] = 1;
    for (unsigned f = 1; f <= FW_AXIS_KEYS; f++) {
        keys[n] = FCP_CFG_AXIS(0, f), vals[n++] = (int32_t)config_axis_field(&m, f);
    }
    put_record(d, STORE_LAYOUT, keys, vals, n);
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT_EQ(d->core.cfg.dev[FW_DK_QUEUE_LOW_MARK], 7);
    EXPECT_EQ(d->core.cfg.dev[FW_DK_WATCHDOG_DEFAULT_MS], 0); /* missing: default */
    EXPECT_EQ(d->core.cfg.configured, 1);
    EXPECT(memcmp(&d->core.cfg.axis[0], &m, sizeof m) == 0);
    EXPECT(d->core.store.migrated);
    EXPECT_EQ(d->core.store.skipped, 1);
    EXPECT_EQ(d->core.sm.fault, FCP_FAULT_NONE);
    /* the next save writes the current layout with every key */
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK);
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT(!d->core.store.migrated);
    EXPECT_EQ(d->core.cfg.dev[FW_DK_QUEUE_LOW_MARK], 7);
    /* an incomplete axis (one key missing) stays unconfigured */
    put_record(d, STORE_LAYOUT, keys, vals, (uint16_t)(n - 1));
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT_EQ(d->core.cfg.configured, 0);
    EXPECT(d->core.store.migrated);
    /* a record of a newer layout (a downgrade) is not loaded */
    put_record(d, STORE_LAYOUT + 1, keys, vals, n);
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT_EQ(d->core.cfg.configured, 0);
    EXPECT_EQ(d->core.sm.fault, FCP_FAULT_CONFIG_CORRUPT);
    tdev_free(d);
}

/* A failing flash: CONFIG_SAVE answers FLASH and the previous record stays in effect. */
static void test_flash_failure(void)
{
    struct tdev *d = tdev_new(3, HZ, 0);
    EXPECT_EQ(tdev_configure(d, 0, NULL), FCP_MSG_ACK);
    EXPECT_EQ(tdev_simple(d, FCP_MSG_CONFIG_SAVE), FCP_MSG_ACK);
    struct fw_config saved = d->core.cfg;
    EXPECT_EQ(tdev_configure(d, 1, NULL), FCP_MSG_ACK);
    d->hal.power_off = true; /* every flash operation fails */
    fcp_msg_t req, rsp;
    fcp_msg_init(&req, FCP_MSG_CONFIG_SAVE, 0);
    EXPECT_EQ(tdev_request(d, &req, &rsp), FCP_MSG_ERROR);
    EXPECT_EQ(rsp.u.error.error, FCP_ERR_FLASH);
    d->hal.power_off = false;
    EXPECT_EQ(tdev_reboot(d), FW_CORE_INIT_OK);
    EXPECT(same_config(&d->core.cfg, &saved));
    tdev_free(d);
}

int main(void)
{
    test_field_indices();
    test_defaults_and_keys();
    test_save_reload();
    test_save_unsupported();
    test_power_cut();
    test_first_save_cut();
    test_corrupt();
    test_versions();
    test_flash_failure();
    TEST_DONE();
}
