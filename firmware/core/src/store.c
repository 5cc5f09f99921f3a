/* store.c — configuration records in two alternating flash slots (format and power-cut rules in store.h).
 * SPDX-License-Identifier: MIT */
#include "fwcore/store.h"

#include <string.h>

#include "fcproto/crc.h"
#include "fcproto/messages.h"

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v)
{
    for (unsigned i = 0; i < 4; i++) {
        p[i] = (uint8_t)(v >> (8u * i));
    }
}

static uint16_t get16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* CRC over the header without its crc field, then the entries. */
static uint32_t record_crc(const uint8_t *buf, uint16_t count)
{
    uint32_t crc = fcp_crc32(buf, 12);
    return fcp_crc32_update(crc, buf + STORE_HEADER, (size_t)count * STORE_ENTRY);
}

uint32_t store_encode(const struct fw_config *cfg, uint32_t seq, uint8_t *buf)
{
    uint16_t n = 0;
    uint8_t *e = buf + STORE_HEADER;
    static const uint16_t dev_keys[FW_DK_COUNT] = {
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc) (key),
#include "fcproto/config.def"
#undef FCP_CFG
    };
    for (unsigned i = 0; i < FW_DK_COUNT; i++, n++) {
        put16(e + n * STORE_ENTRY, dev_keys[i]);
        put32(e + n * STORE_ENTRY + 2, (uint32_t)cfg->dev[i]);
    }
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (!(cfg->configured & (1u << a))) {
            continue;
        }
        for (unsigned f = 1; f <= FW_AXIS_KEYS; f++, n++) {
            int32_t v = 0;
            (void)config_get(cfg, FCP_CFG_AXIS(a, f), &v);
            put16(e + n * STORE_ENTRY, FCP_CFG_AXIS(a, f));
            put32(e + n * STORE_ENTRY + 2, (uint32_t)v);
        }
    }
    put32(buf, STORE_MAGIC);
    put16(buf + 4, STORE_LAYOUT);
    put16(buf + 6, n);
    put32(buf + 8, seq);
    put32(buf + 12, record_crc(buf, n));
    return STORE_HEADER + (uint32_t)n * STORE_ENTRY;
}

bool store_migrate(uint16_t layout, uint8_t *entries, uint16_t *count)
{
    /* Layout 1 is the first record format: nothing older exists. A future layout N adds here the conversion of
     * layout N-1 entries (renumbered keys, rescaled values) and falls through to the next step. */
    (void)entries;
    (void)count;
    return layout == STORE_LAYOUT;
}

/* Decode the entries of a validated record into *cfg (starting from defaults). An axis needs all its keys and
 * a valid combination; anything unusable is counted in s->skipped and marks the record migrated. */
static void decode_entries(struct store *s, const uint8_t *e, uint16_t n, const struct hal_ops *hal,
                           struct fw_config *cfg)
{
    const uint32_t all = ((1u << FW_AXIS_KEYS) - 1u) << 1;
    uint32_t present[HAL_MAX_AXES] = {0};
    unsigned dev_seen = 0;
    config_defaults(cfg);
    for (uint16_t i = 0; i < n; i++, e += STORE_ENTRY) {
        uint16_t key = get16(e);
        int32_t value = (int32_t)get32(e + 2);
        fcp_cfg_info_t info;
        unsigned a = ((unsigned)key - 0x1000u) >> 8, f = key & 0xFFu;
        if (!fcp_cfg_lookup(key, &info) || value < info.min || value > info.max) {
            s->skipped++;
        } else if (key < 0x1000u) {
            int changed;
            fcp_diag_t d;
            dev_seen += config_set(cfg, hal, key, value, &changed, &d) == FCP_ERR_OK;
        } else if (a < HAL_MAX_AXES && f >= 1u && f <= FW_AXIS_KEYS) {
            config_axis_set_field(&cfg->axis[a], f, value);
            present[a] |= 1u << f;
        } else {
            s->skipped++;
        }
    }
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        fcp_diag_t d;
        if (present[a] == all && config_validate_axis(hal, &cfg->axis[a], &d) == FCP_ERR_OK) {
            cfg->configured |= (uint8_t)(1u << a);
        } else if (present[a] != 0) {
            s->migrated = true; /* incomplete or invalid axis: left unconfigured */
            s->skipped++;
            cfg->axis[a] = (fcp_configure_axis_msg_t){.axis = (uint8_t)a};
        }
    }
    if (dev_seen != FW_DK_COUNT) {
        s->migrated = true; /* written by a firmware without some of today's keys: defaults fill in */
    }
}

bool store_decode(struct store *s, const uint8_t *buf, uint32_t len, const struct hal_ops *hal, struct fw_config *cfg,
                  uint32_t *seq, bool *magic_ok)
{
    *magic_ok = len >= STORE_HEADER && get32(buf) == STORE_MAGIC;
    if (!*magic_ok) {
        return false;
    }
    uint16_t layout = get16(buf + 4), n = get16(buf + 6);
    if (layout == 0 || layout > STORE_LAYOUT || n > STORE_MAX_ENTRIES ||
        len < STORE_HEADER + (uint32_t)n * STORE_ENTRY || record_crc(buf, n) != get32(buf + 12)) {
        return false;
    }
    uint8_t *entries = s->buf + STORE_HEADER;
    if (entries != buf + STORE_HEADER) {
        memcpy(entries, buf + STORE_HEADER, (size_t)n * STORE_ENTRY);
    }
    if (!store_migrate(layout, entries, &n)) {
        return false;
    }
    s->migrated = layout != STORE_LAYOUT;
    s->skipped = 0;
    decode_entries(s, entries, n, hal, cfg);
    *seq = get32(buf + 8);
    return true;
}

/* Read and decode slot `slot` into *cfg. */
static bool load_slot(struct store *s, const struct hal_ops *hal, uint8_t slot, struct fw_config *cfg, uint32_t *seq,
                      bool *magic_ok)
{
    *magic_ok = false;
    if (hal->flash_read(hal->ctx, slot, 0, s->buf, STORE_HEADER) != HAL_FLASH_OK) {
        return false;
    }
    uint16_t n = get16(s->buf + 6);
    uint32_t len = STORE_HEADER + (uint32_t)(n > STORE_MAX_ENTRIES ? 0 : n) * STORE_ENTRY;
    if (len > hal->config_slot_size ||
        hal->flash_read(hal->ctx, slot, STORE_HEADER, s->buf + STORE_HEADER, len - STORE_HEADER) != HAL_FLASH_OK) {
        *magic_ok = get32(s->buf) == STORE_MAGIC;
        return false;
    }
    return store_decode(s, s->buf, len, hal, cfg, seq, magic_ok);
}

enum store_load_result store_load(struct store *s, const struct hal_ops *hal, struct fw_config *cfg)
{
    struct fw_config tmp[HAL_CONFIG_SLOTS];
    uint32_t seq[HAL_CONFIG_SLOTS];
    bool valid[HAL_CONFIG_SLOTS], magic[HAL_CONFIG_SLOTS], migrated[HAL_CONFIG_SLOTS];
    uint16_t skipped[HAL_CONFIG_SLOTS];
    s->current = -1;
    s->seq = 0;
    for (uint8_t i = 0; i < HAL_CONFIG_SLOTS; i++) {
        valid[i] = load_slot(s, hal, i, &tmp[i], &seq[i], &magic[i]);
        migrated[i] = s->migrated;
        skipped[i] = s->skipped;
    }
    int best = -1;
    for (int i = 0; i < (int)HAL_CONFIG_SLOTS; i++) {
        if (valid[i] && (best < 0 || (int32_t)(seq[i] - seq[best]) > 0)) {
            best = i;
        }
    }
    config_defaults(cfg);
    s->migrated = false;
    s->skipped = 0;
    if (best < 0) {
        return (magic[0] || magic[1]) ? STORE_CORRUPT : STORE_EMPTY;
    }
    *cfg = tmp[best];
    s->current = (int8_t)best;
    s->seq = seq[best];
    s->migrated = migrated[best];
    s->skipped = skipped[best];
    return STORE_LOADED;
}

fcp_err_t store_save(struct store *s, const struct hal_ops *hal, const struct fw_config *cfg)
{
    uint32_t align = hal->flash_align;
    uint8_t slot = (uint8_t)(s->current == 0 ? 1 : 0);
    uint32_t len = store_encode(cfg, s->seq + 1u, s->buf);
    uint32_t padded = (len + align - 1u) / align * align;
    uint32_t first = (4u + align - 1u) / align * align; /* the aligned block holding the magic ends here */
    memset(s->buf + len, 0xFF, padded - len);
    if (padded > hal->config_slot_size) {
        return FCP_ERR_INTERNAL;
    }
    if (hal->watchdog_kick != NULL) {
        hal->watchdog_kick(hal->ctx);
    }
    if (hal->flash_erase(hal->ctx, slot) != HAL_FLASH_OK ||
        hal->flash_program(hal->ctx, slot, first, s->buf + first, padded - first) != HAL_FLASH_OK ||
        hal->flash_program(hal->ctx, slot, 0, s->buf, first) != HAL_FLASH_OK) {
        return FCP_ERR_FLASH;
    }
    /* Verify by reading the record back and decoding it like a boot would. */
    struct fw_config check;
    uint32_t seq;
    bool magic;
    struct store probe = *s;
    if (!load_slot(&probe, hal, slot, &check, &seq, &magic) || seq != s->seq + 1u) {
        return FCP_ERR_FLASH;
    }
    s->current = (int8_t)slot;
    s->seq++;
    s->migrated = false;
    s->skipped = 0;
    return FCP_ERR_OK;
}
