/* Protocol constants and enumerations of the filtercam gantry protocol, generated from the .def tables.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_CODES_H
#define FCPROTO_CODES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Protocol version; see PROTOCOL.md "Versioning". A host refuses a device whose major differs. */
#define FCP_PROTO_MAJOR 1
#define FCP_PROTO_MINOR 0

/** Largest rate difference between the device clock and a host clock a host must allow for (parts per million:
 *  the crystal tolerance of both sides, PROTOCOL.md §7). */
#define FCP_CLOCK_DRIFT_PPM 100u

/** Axes addressable by the protocol (arrays in messages have this many elements). */
#define FCP_MAX_AXES              4
/** Value of a field index / axis meaning "none". */
#define FCP_NONE_U8               0xFFu
/** move_id used in TRIGGER_FIRED for a TRIGGER request, and STATUS_RSP.current_move_id when idle. */
#define FCP_MOVE_ID_NONE          0xFFFFu
/** Magic values that REBOOT and DETACH must carry ('RBOT', 'DFFU' little-endian). */
#define FCP_REBOOT_MAGIC          0x54424F52u
#define FCP_DETACH_MAGIC          0x55464644u
/** Configuration key of CONFIGURE_AXIS field `field` (1..12) of axis `axis` (0..3). */
#define FCP_CFG_AXIS(axis, field) ((uint16_t)(0x1000u + 0x100u * (unsigned)(axis) + (unsigned)(field)))

/** Error codes (errors.def); also the return type of every codec function. */
typedef enum fcp_err {
#define FCP_ERROR(v, NAME, wire, meaning, remedy, field, detail) FCP_ERR_##NAME = (v),
#include "fcproto/errors.def"
#undef FCP_ERROR
    FCP_ERR_COUNT_
} fcp_err_t;

/** Device states (states.def). */
typedef enum fcp_state {
#define FCP_STATE(v, NAME, doc) FCP_STATE_##NAME = (v),
#include "fcproto/states.def"
#undef FCP_STATE
    FCP_STATE_COUNT_
} fcp_state_t;

/** State bits for the acceptance masks of messages.def: FCP_SB_<STATE> = 1 << FCP_STATE_<STATE>. */
enum {
#define FCP_STATE(v, NAME, doc) FCP_SB_##NAME = (1u << (v)),
#include "fcproto/states.def"
#undef FCP_STATE
    FCP_SB_ALL = (1u << FCP_STATE_COUNT_) - 1u
};

/** Fault codes (faults.def). */
typedef enum fcp_fault {
#define FCP_FAULT(v, NAME, meaning, remedy, detail) FCP_FAULT_##NAME = (v),
#include "fcproto/faults.def"
#undef FCP_FAULT
    FCP_FAULT_COUNT_
} fcp_fault_t;

/** Bit masks (FCP_CAP_*, FCP_AXIS_FLAG_*, FCP_MOVE_FLAG_*, FCP_AUX_OUT_*, FCP_AUX_IN_*) and enumerations
 *  (FCP_MOVE_* results of MOVE_DONE, FCP_BOARD_*) from bits.def. */
enum {
#define FCP_BIT(group, v, NAME, doc)  FCP_##group##_##NAME = (1u << (v)),
#define FCP_ENUM(group, v, NAME, doc) FCP_##group##_##NAME = (v),
#include "fcproto/bits.def"
#undef FCP_BIT
#undef FCP_ENUM
    FCP_BITS_END_
};

/** Configuration keys (config.def): FCP_CFG_<NAME>. */
enum {
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc) FCP_CFG_##NAME = (key),
#include "fcproto/config.def"
#undef FCP_CFG
    FCP_CFG_END_
};

/** Message ids (messages.def): FCP_MSG_<NAME>. */
typedef enum fcp_msg_id {
#define FCP_MSG(id, NAME, name, dir, accept, reply, timeout, doc, fields) FCP_MSG_##NAME = (id),
#include "fcproto/messages.def"
#undef FCP_MSG
    FCP_MSG_NONE = 0
} fcp_msg_id_t;

/** Message directions. */
typedef enum fcp_dir { FCP_DIR_REQUEST = 0, FCP_DIR_RESPONSE = 1, FCP_DIR_EVENT = 2 } fcp_dir_t;

/** Diagnostic detail of a BAD_VALUE (and other) verdicts: which field, which limit. */
typedef struct fcp_diag {
    uint8_t field;  /**< index of the offending field in the message, FCP_NONE_U8 if none */
    int32_t detail; /**< violated limit, or other error-specific value (see PROTOCOL.md) */
} fcp_diag_t;

/** Symbolic name of an error code ("BAD_CRC"), or "UNKNOWN" for a value outside the table. */
const char *fcp_err_name(fcp_err_t err);
/** One-sentence meaning of an error code. */
const char *fcp_err_meaning(fcp_err_t err);
/** What the user should do about an error code. */
const char *fcp_err_remedy(fcp_err_t err);
/** True if the error code may be sent in an ERROR response (column `wire` of errors.def). */
bool fcp_err_on_wire(fcp_err_t err);

/** Symbolic name of a fault code, or "UNKNOWN". */
const char *fcp_fault_name(fcp_fault_t fault);
/** One-sentence meaning of a fault code. */
const char *fcp_fault_meaning(fcp_fault_t fault);
/** What the user should do about a fault code. */
const char *fcp_fault_remedy(fcp_fault_t fault);

/** Symbolic name of a state ("IDLE"), or "UNKNOWN". */
const char *fcp_state_name(fcp_state_t state);
/** Description of a state. */
const char *fcp_state_doc(fcp_state_t state);
/** True if a device in `state` executes request `msg_id` (acceptance column of messages.def). */
bool fcp_state_accepts(fcp_state_t state, uint8_t msg_id);

/** Configuration key metadata (config.def, plus the generated per-axis keys). */
typedef struct fcp_cfg_info {
    uint16_t key;
    const char *name; /**< e.g. "QUEUE_LOW_MARK", or the CONFIGURE_AXIS field name for an axis key */
    const char *unit;
    int64_t min, max, def;
    const char *doc;
} fcp_cfg_info_t;

/** Look up a configuration key; fills *info and returns true if known (device keys and FCP_CFG_AXIS keys;
 *  axis keys report def = 0, min/max from the CONFIGURE_AXIS field). */
bool fcp_cfg_lookup(uint16_t key, fcp_cfg_info_t *info);

#ifdef __cplusplus
}
#endif
#endif
