/* fcsim: a simulated filtercam gantry controller — the unchanged firmware core on a simulated HAL, USB-level API.
 * SPDX-License-Identifier: MIT
 *
 * One `struct fcsim` is one controller board: the firmware core (fwcore) running on simulated hardware
 * (virtual clock, step timer, step/dir-driven steppers, limit switches, trigger and aux outputs, interlock
 * input, flash persisted to a file) behind a simulated USB device (descriptors from the protocol's tables,
 * bulk OUT/IN endpoints with 64-byte packet semantics, DFU runtime and MS OS 2.0 requests).
 *
 * Time. Virtual time starts at 0 µs at creation and never goes back (a reset or power cycle does not reset
 * it; the firmware's own clock restarts at 0 then). Two modes:
 *   FCSIM_CLOCK_FAST (default): virtual time is decoupled from wall time. It advances only inside
 *     fcsim_advance() (by exactly the amount asked) and inside fcsim_run() while the machine is busy
 *     (motion, settling, trigger pulses: any hardware event is scheduled); an idle machine's time stands still,
 *     so a host watchdog or timeout does not expire just because the host is slow. Events are processed as fast
 *     as the CPU allows.
 *   FCSIM_CLOCK_REALTIME: virtual time follows CLOCK_MONOTONIC (µs since creation); fcsim_run() catches up to
 *     the wall clock; fcsim_next_deadline() tells a caller when to call it next. For timing measurements.
 *
 * Who drives. fcsim has no threads of its own: the firmware core runs only inside fcsim_* calls, on the caller's
 * thread. A host "waiting for the device" calls fcsim_run() (then fcsim_bulk_in()) in its poll loop.
 *
 * Thread safety. Every function taking a `struct fcsim *` locks that controller's mutex for its duration, so one
 * handle may be shared by several threads (calls are serialised); different handles share no state and run in
 * parallel. fcsim_destroy() must not race other calls on the same handle. There is no global state.
 *
 * Errors. Functions return FC_OK (0) or a count (>= 0) on success and a negative fc_result code (filtercam/result.h:
 * one table for the host library and the simulator; fc_result_message() describes it) on failure.
 */
#ifndef FCSIM_SIM_H
#define FCSIM_SIM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FCSIM_MAX_AXES    4u         /**< the firmware drives 2..4 axes */
#define FCSIM_PACKET_SIZE 64u        /**< full-speed bulk max packet size */
#define FCSIM_NOW         UINT64_MAX /**< fault time meaning "immediately" */

/** Clock modes (see the file comment). */
enum fcsim_clock_mode { FCSIM_CLOCK_FAST = 0, FCSIM_CLOCK_REALTIME = 1 };

/** Limit switch contact type: normally open (closes when the head reaches it) or normally closed. */
enum fcsim_switch_type { FCSIM_SWITCH_NO = 0, FCSIM_SWITCH_NC = 1 };

/** Which end of an axis a limit switch sits at. */
enum fcsim_end { FCSIM_END_MIN = 0, FCSIM_END_MAX = 1 };

/** Injected switch condition. */
enum fcsim_switch_fault {
    FCSIM_SWITCH_WORKING = 0, /**< follows the head position */
    FCSIM_SWITCH_STUCK = 1,   /**< reads "pressed" whatever the head does */
    FCSIM_SWITCH_MISSING = 2, /**< never reads "pressed" (broken wire, switch knocked off) */
};

/** One limit switch. Electrical level seen by the firmware: NO → high when pressed; NC → low when pressed (so the
 *  firmware's LIMIT_ACTIVE_LOW bit must be 1 for an NC switch). */
struct fcsim_switch_cfg {
    bool present;                /**< false: no switch fitted at this end (input reads "not pressed") */
    enum fcsim_switch_type type; /**< NO or NC */
    double position_mm;          /**< pressed while the head is at or beyond this (≤ for MIN, ≥ for MAX) */
    uint32_t bounce_us;          /**< after each change the level chatters for this long (0: clean) */
};

/** The mechanics of one axis, in the simulator's physical frame (mm). */
struct fcsim_axis_cfg {
    double steps_per_mm; /**< true mechanical steps per mm (the firmware is configured separately) */
    double start_mm;     /**< head position at creation (power-on) */
    double stop_min_mm;  /**< hard mechanical stops: steps beyond them are lost (the head stalls) */
    double stop_max_mm;
    struct fcsim_switch_cfg limit[2]; /**< [FCSIM_END_MIN], [FCSIM_END_MAX] */
};

/** Direction of link traffic a link fault applies to. */
enum fcsim_link_dir { FCSIM_DIR_OUT = 1, FCSIM_DIR_IN = 2, FCSIM_DIR_BOTH = 3 };

/** Kinds of injectable fault (struct fcsim_fault). */
enum fcsim_fault_kind {
    FCSIM_FAULT_SEED = 0,         /**< reseed the fault PRNG: `value` */
    FCSIM_FAULT_LINK_DROP,        /**< drop whole bulk transfers with `probability` in `dir` */
    FCSIM_FAULT_LINK_CORRUPT,     /**< flip one random bit of a transfer with `probability` in `dir` */
    FCSIM_FAULT_MISSED_STEPS,     /**< drop `probability` of step pulses on `axis` (0 restores) */
    FCSIM_FAULT_SWITCH,           /**< set `axis`/`end` switch to `sw` */
    FCSIM_FAULT_UNPLUG,           /**< USB cable pulled: host side sees no device; firmware keeps running */
    FCSIM_FAULT_REPLUG,           /**< USB cable back: the device enumerates again */
    FCSIM_FAULT_RESET,            /**< MCU reset: core restarts from init, RAM lost, flash kept, USB re-enumerates */
    FCSIM_FAULT_POWER_LOSS,       /**< power cut then restored: like reset, outputs drop, the head stays put */
    FCSIM_FAULT_POWER_LOSS_FLASH, /**< arm: cut power when `value` more flash bytes have been programmed */
    FCSIM_FAULT_POWER_LOSS_ERASE, /**< arm: cut power during the `value`-th flash erase from now (1 = next) */
};

/** One fault, applied at virtual time `at_us` (FCSIM_NOW: at once). Unused fields are ignored. */
struct fcsim_fault {
    enum fcsim_fault_kind kind;
    uint64_t at_us;
    enum fcsim_link_dir dir;    /**< LINK_* */
    uint8_t axis;               /**< MISSED_STEPS, SWITCH */
    enum fcsim_end end;         /**< SWITCH */
    enum fcsim_switch_fault sw; /**< SWITCH */
    double probability;         /**< LINK_*, MISSED_STEPS: 0..1 */
    uint64_t value;             /**< SEED: seed; POWER_LOSS_FLASH: bytes; POWER_LOSS_ERASE: erase count */
};

/** Creation parameters; fill with fcsim_config_default() then change what you need. */
struct fcsim_config {
    uint32_t axes; /**< 2..4 (default 3) */
    struct fcsim_axis_cfg axis[FCSIM_MAX_AXES];
    const char *flash_path;      /**< file holding the config flash; NULL: RAM only (lost on destroy) */
    enum fcsim_clock_mode clock; /**< default FCSIM_CLOCK_FAST */
    uint32_t uid[3];             /**< the MCU's 96-bit unique id; the USB serial is its 24 hex digits */
    const char *faults;          /**< fault plan in the text syntax of fcsim_inject_spec(); may be NULL */
    uint64_t seed;               /**< fault PRNG seed (default 1) */
    uint32_t loop_period_us;     /**< virtual period of the firmware main loop when busy (default 20) */
    uint32_t inputs;             /**< initial FCSIM_IN_* bits that are true (default interlock closed,
                                                  power good) */
    uint32_t step_timer_hz;      /**< step timer frequency (default 96 MHz, as the STM32F411 port) */
    bool trigger_active_low;     /**< camera wiring: a pulse is the pin LOW (default false; must match
                                                  the firmware's TRIGGER_ACTIVE_LOW) */
};

/** Set `uid` from a serial-number string of 1..24 hex digits (left-padded with zeros to 24, the protocol's serial
 *  layout: uid[0] first, most significant nibble first). FC_ERR_INVALID_ARGUMENT for anything else. */
int fcsim_uid_from_serial(const char *serial, uint32_t uid[3]);

/** Fill `cfg` with defaults: 3 axes, 80 steps/mm, travel 0..300 mm with NO min and max switches at 0 and 300,
 *  stops at -5 and 305, start at 100 mm, 200 µs bounce, no flash file, fast clock, uid from `index`
 *  (so controllers 0, 1, … get distinct serial numbers), no faults. */
void fcsim_config_default(struct fcsim_config *cfg, uint32_t index);

struct fcsim;

/** Create a controller and boot its firmware (fw_core_init). Loads the flash file if it exists (it must then
 *  be exactly the flash size), creates it erased otherwise. The device starts attached. */
int fcsim_create(const struct fcsim_config *cfg, struct fcsim **out);

/** Destroy a controller (flash is already on disk: every program/erase is persisted when it happens). NULL ok. */
void fcsim_destroy(struct fcsim *sim);

/* ---------------------------------------------------------------- USB device */

/** Host→device bulk OUT transfer of `len` bytes (split into 64-byte packets; a short packet ends it). Returns `len`
 *  when accepted, FC_ERR_AGAIN if the endpoint NAKs (receive buffer full: run, then retry),
 *  FC_ERR_NO_DEVICE when not attached. An injected link fault may drop or corrupt the transfer silently. */
int fcsim_bulk_out(struct fcsim *sim, const uint8_t *data, size_t len);

/** Device→host bulk IN transfer into `buf` (non-blocking): takes whole packets queued by the firmware until a
 *  short packet or `cap` bytes. Returns the byte count (0 for a zero-length packet), FC_ERR_AGAIN when nothing
 *  is queued, FC_ERR_CAPACITY if a packet does not fit the remaining space (nothing taken),
 *  FC_ERR_NO_DEVICE when not attached. */
int fcsim_bulk_in(struct fcsim *sim, uint8_t *buf, size_t cap);

/** fcsim_bulk_in(), but if nothing is queued, fcsim_run(sim, 0) first and try once more: what a host transport
 *  polling for input calls (one call per poll; it never blocks in wall time in fast mode). */
int fcsim_bulk_in_run(struct fcsim *sim, uint8_t *buf, size_t cap);

/** A USB SETUP packet (fields host-endian; put on the wire little-endian by the transports). */
struct fcsim_setup {
    uint8_t bmRequestType;
    uint8_t bRequest;
    uint16_t wValue;
    uint16_t wIndex;
    uint16_t wLength;
};

/** A control transfer on endpoint 0: standard requests (GET_DESCRIPTOR device / configuration / string / BOS,
 *  GET/SET_CONFIGURATION, GET/SET_INTERFACE, GET_STATUS, CLEAR/SET_FEATURE), the DFU runtime requests
 *  (DFU_DETACH, DFU_GETSTATUS, DFU_GETSTATE) and the MS OS 2.0 vendor request. Device-to-host: up to wLength
 *  bytes are written to `data` (which must hold wLength) and the count is returned. Host-to-device: wLength
 *  bytes are read from `data`; returns wLength. Unsupported: FC_ERR_STALL. */
int fcsim_control(struct fcsim *sim, const struct fcsim_setup *setup, uint8_t *data);

/** The device descriptor followed by the full configuration descriptor, as Linux's sysfs `descriptors` file
 *  holds them. Copies up to `cap` bytes; returns the total length (even if larger than cap). */
int fcsim_descriptors(struct fcsim *sim, uint8_t *buf, size_t cap);

/** The serial-number string (NUL-terminated, ASCII) into `buf`. Returns its length or FC_ERR_INVALID_ARGUMENT if cap is small. */
int fcsim_serial(struct fcsim *sim, char *buf, size_t cap);

/** Overall state. */
struct fcsim_info {
    uint64_t now_us;         /**< virtual time */
    bool attached;           /**< the host can see the USB device */
    bool powered;            /**< false only transiently; always true between calls */
    bool bootloader;         /**< DFU_DETACH or the reboot-to-bootloader command happened: app not running */
    uint8_t configuration;   /**< bConfigurationValue (1 after enumeration, 0 after SET_CONFIGURATION 0) */
    uint32_t boots;          /**< firmware starts (1 after create; +1 per reset / power cycle) */
    uint32_t usb_generation; /**< +1 each time the device (re)enumerates; a changed value = host must reopen */
    uint32_t axes;
    uint64_t dropped_out, dropped_in, corrupted_out, corrupted_in; /**< link fault counters */
};

/** Fill `info` with the current state. */
int fcsim_info(struct fcsim *sim, struct fcsim_info *info);

/* ---------------------------------------------------------------- an external USB controller */

struct dcd_ops;
struct usbd;

/** fcsim_create(), but the firmware's USB stack runs on the device controller driver `dcd` (firmware/usb/dcd.h,
 *  e.g. Linux raw_gadget) instead of the in-process host: the host is then a real one, and fcsim_bulk_*() and
 *  fcsim_control() return FC_ERR_STATE. Needs FCSIM_CLOCK_REALTIME. The board calls dcd->connect() from inside
 *  fcsim calls (with the handle locked); the controller reports its events with fcsim_usb_event(). */
int fcsim_create_on(const struct fcsim_config *cfg, const struct dcd_ops *dcd, void *dcd_ctx, struct fcsim **out);

/** Run fn(usb, arg) as the USB interrupt of the board (handle locked): fn calls the usbd_on_*() event functions.
 *  Then the firmware's main loop runs. FC_ERR_NO_DEVICE (fn not called) while the device is off the bus. */
int fcsim_usb_event(struct fcsim *sim, void (*fn)(struct usbd *usb, void *arg), void *arg);

/* ---------------------------------------------------------------- clock */

/** Let the device run. Fast mode: process events until the machine is idle, or until the firmware has queued
 *  bulk IN data, or `max_us` of virtual time has passed (0: a default of 1 s), whichever is first. Real-time mode:
 *  process every event up to the wall clock (max_us ignored). Returns FC_OK. */
int fcsim_run(struct fcsim *sim, uint64_t max_us);

/** Fast mode only: advance virtual time by exactly `us`, processing every event on the way (busy or idle).
 *  Real-time mode: FC_ERR_STATE. */
int fcsim_advance(struct fcsim *sim, uint64_t us);

/** Fast mode only: run until idle or `max_us` passed; `*ran_us` (may be NULL) gets the virtual time used.
 *  Returns FC_OK if idle was reached, FC_ERR_AGAIN if max_us ran out first. */
int fcsim_run_until_idle(struct fcsim *sim, uint64_t max_us, uint64_t *ran_us);

/** Virtual time now, µs. */
uint64_t fcsim_now_us(struct fcsim *sim);

/** Real-time mode: the CLOCK_MONOTONIC time (ns) of virtual time `virtual_us` (e.g. a trigger pulse's edge, for a
 *  camera that stamps its frames in that clock). FC_ERR_STATE in fast mode. */
int fcsim_monotonic_ns(struct fcsim *sim, uint64_t virtual_us, uint64_t *monotonic_ns);

/** Real-time mode: the CLOCK_MONOTONIC time (ns) at which the next event is due, so a caller can sleep until
 *  then and call fcsim_run(). Returns FC_OK, FC_ERR_AGAIN when nothing is scheduled (sleep until input),
 *  or FC_ERR_STATE in fast mode (time there is not the wall's). */
int fcsim_next_deadline(struct fcsim *sim, uint64_t *monotonic_ns);

/* ---------------------------------------------------------------- observation */

/** One axis as the physical world sees it. */
struct fcsim_axis_state {
    int64_t steps;    /**< head position in motor steps from the physical origin */
    double mm;        /**< steps / steps_per_mm */
    bool pressed[2];  /**< limit switch physically pressed (after bounce), [FCSIM_END_MIN/MAX] */
    bool level[2];    /**< electrical level the firmware reads now (includes faults, NO/NC and bounce) */
    bool dir;         /**< direction pin level */
    bool enabled;     /**< driver enable as the firmware set it (steps ignored when disabled) */
    uint64_t pulses;  /**< step pulses the firmware emitted */
    uint64_t missed;  /**< pulses dropped by an injected missed-steps fault */
    uint64_t stalled; /**< pulses lost against a hard stop */
};

/** Physical state of axis `axis` (0-based). FC_ERR_RANGE for a bad axis. */
int fcsim_axis(struct fcsim *sim, unsigned axis, struct fcsim_axis_state *out);

/** One camera trigger pulse seen on the trigger output. */
struct fcsim_trigger_pulse {
    uint64_t start_us, end_us;       /**< virtual times of the rising and falling edge (end 0: still high) */
    uint64_t device_start_us;        /**< the firmware's own clock at the rising edge */
    double start_mm[FCSIM_MAX_AXES]; /**< head position at each edge */
    double end_mm[FCSIM_MAX_AXES];
};

/** Number of trigger pulses since creation (kept across resets; the log holds the last 16384). */
uint64_t fcsim_trigger_count(struct fcsim *sim);

/** Copy pulses with absolute index first, first+1, … (at most `cap`) into `out`; returns the count copied.
 *  FC_ERR_RANGE if `first` is older than the kept window. */
int fcsim_trigger_log(struct fcsim *sim, uint64_t first, struct fcsim_trigger_pulse *out, size_t cap);

/** Inputs other than the limit switches, by meaning (the simulator applies the HAL's fixed pin polarities). */
enum fcsim_input {
    FCSIM_IN_ESTOP_PRESSED = 0,    /**< e-stop button pressed */
    FCSIM_IN_INTERLOCK_CLOSED = 1, /**< interlock loop closed (safe) */
    FCSIM_IN_AUX0 = 2,             /**< auxiliary input 0 active */
    FCSIM_IN_AUX1 = 3,             /**< auxiliary input 1 active */
    FCSIM_IN_DRIVER_FAULT = 4,     /**< a stepper driver signals a fault */
    FCSIM_IN_POWER_GOOD = 5,       /**< motor supply present */
    FCSIM_IN_COUNT = 6
};

/** Outputs and inputs now. */
struct fcsim_io_state {
    bool trigger;         /**< camera trigger pin level */
    uint32_t aux_on;      /**< bit n: aux output n on (0 light-source power, 1 filter slide, 2, 3 spare) */
    uint32_t enabled;     /**< bit a: driver of axis a enabled */
    uint32_t aux_changes; /**< aux output writes that changed a level, since creation */
    uint32_t inputs;      /**< bit FCSIM_IN_*: that input is true */
    uint32_t pins;        /**< raw input pin levels the firmware reads (HAL_IN_* layout of firmware/hal/hal.h) */
};

/** Current I/O state. */
int fcsim_io(struct fcsim *sim, struct fcsim_io_state *out);

/** Set input `input` (enum fcsim_input) to `value`. FC_ERR_RANGE for a bad input. */
int fcsim_set_input(struct fcsim *sim, unsigned input, bool value);

/* ---------------------------------------------------------------- faults */

/** Apply (or schedule, if at_us is in the future) one fault. */
int fcsim_inject(struct fcsim *sim, const struct fcsim_fault *fault);

/** Parse and apply a fault plan, comma-separated (times in µs, or with suffix us / ms / s; "@T" = at virtual T):
 *    seed=N  drop=P  drop-out=P  drop-in=P  corrupt=P  corrupt-out=P  corrupt-in=P
 *    missed-steps=AXIS:P  stuck=AXIS:min|max  missing=AXIS:min|max  working=AXIS:min|max
 *    unplug[@T]  replug[@T]  reset[@T]  power-loss[@T]  power-loss-flash=BYTES  power-loss-erase=N
 *  e.g. "seed=7,drop=0.05,corrupt-in=0.01,unplug@2s,replug@3s". All or nothing: on a syntax error nothing is
 *  applied, FC_ERR_INVALID_ARGUMENT is returned and `err` (may be NULL) gets a one-line message. */
int fcsim_inject_spec(struct fcsim *sim, const char *spec, char *err, size_t errlen);

/** Parse a fault plan without applying it (same syntax); used to check command-line options. */
int fcsim_parse_faults(const char *spec, struct fcsim_fault *out, size_t cap, size_t *n, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
