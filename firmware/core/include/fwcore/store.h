/* store.h — persistent configuration: versioned, CRC-protected records alternating between two flash slots.
 * SPDX-License-Identifier: MIT
 *
 * Record (little-endian), written to the slot that does NOT hold the newest valid record:
 *     0  u32 magic    STORE_MAGIC ("FCFG")
 *     4  u16 layout   STORE_LAYOUT (record format version)
 *     6  u16 count    number of entries n
 *     8  u32 seq      save counter: of two valid records the one with the larger seq (modulo 2^32) wins
 *    12  u32 crc      CRC-32 (fcp_crc32) over bytes 0..11 and the entries
 *    16  n x { u16 key, i32 value }   configuration keys of the protocol (config.def keys, FCP_CFG_AXIS keys)
 * A save erases the target slot, programs everything from the first flash_align boundary at or after byte 4, and
 * programs the first aligned block (holding the magic) LAST. A power cut at any byte therefore leaves either no
 * magic in the target slot (the slot reads as empty) or the complete record; the other slot is never touched, so
 * the previous configuration survives every interrupted save.
 *
 * Versions and migration. Entries are keyed by the protocol's configuration keys, so a record written by a
 * firmware that knew fewer keys loads with defaults for the missing ones, and keys this firmware does not know are
 * skipped; an axis missing any of its 12 keys stays unconfigured. Such a record is reported as migrated and is
 * rewritten in the current layout by the next CONFIG_SAVE (never implicitly at boot). A record whose layout is
 * newer than STORE_LAYOUT is not loaded (a downgrade); store_migrate() is where a future layout change converts an
 * older record's entries before they are decoded (layout 1 is the first, so it has no steps yet).
 * A record with the right magic but a bad CRC or an unknown layout, with no valid record in the other slot,
 * yields the defaults and fault CONFIG_CORRUPT.
 */
#ifndef FWCORE_STORE_H
#define FWCORE_STORE_H

#include <stdbool.h>
#include <stdint.h>

#include "fcproto/codes.h"
#include "fwcore/config.h"
#include "hal.h"

#define STORE_MAGIC       0x47464346u /* "FCFG" little-endian */
#define STORE_LAYOUT      1u
#define STORE_HEADER      16u
#define STORE_ENTRY       6u
/** Entries a record may hold; a record fits the smallest allowed slot (512 bytes). */
#define STORE_MAX_ENTRIES ((512u - STORE_HEADER) / STORE_ENTRY)
/** Size of the encode/decode buffer. */
#define STORE_BUF         (STORE_HEADER + STORE_MAX_ENTRIES * STORE_ENTRY + 8u)

/** Outcome of store_load. */
enum store_load_result {
    STORE_EMPTY = 0,  /**< no record in either slot: first boot, defaults in use */
    STORE_LOADED = 1, /**< a valid record was loaded */
    STORE_CORRUPT = 2 /**< only invalid records (magic present): defaults in use, raise CONFIG_CORRUPT */
};

/** Slot bookkeeping (main loop only). */
struct store {
    int8_t current;   /**< slot holding the newest valid record, -1 if none */
    uint32_t seq;     /**< its seq */
    bool migrated;    /**< the loaded record lacked keys or came from an older layout */
    uint16_t skipped; /**< entries of the loaded record that were not used (unknown or invalid keys) */
    uint8_t buf[STORE_BUF];
};

/** Load the newest valid record into *cfg (defaults first). */
enum store_load_result store_load(struct store *s, const struct hal_ops *hal, struct fw_config *cfg);

/** Write *cfg as a new record to the other slot. OK, or FLASH if erase/program/verify failed (the previous
 *  record stays in effect). */
fcp_err_t store_save(struct store *s, const struct hal_ops *hal, const struct fw_config *cfg);

/** Encode *cfg as a record with sequence `seq` into buf (STORE_BUF bytes); returns the record length. */
uint32_t store_encode(const struct fw_config *cfg, uint32_t seq, uint8_t *buf);

/** Decode a record of `len` bytes: true (and *cfg, *seq filled) if magic, layout, count and CRC are valid.
 *  *magic_ok tells whether the magic was there at all. */
bool store_decode(struct store *s, const uint8_t *buf, uint32_t len, const struct hal_ops *hal, struct fw_config *cfg,
                  uint32_t *seq, bool *magic_ok);

/** Upgrade the entries of a record of an older layout in place (returns false if it cannot be upgraded). */
bool store_migrate(uint16_t layout, uint8_t *entries, uint16_t *count);

#endif /* FWCORE_STORE_H */
