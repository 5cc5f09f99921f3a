/* hal.h — the contract between the portable firmware core (firmware/core) and a port (STM32F411, simulator, test HAL).
 * SPDX-License-Identifier: MIT
 *
 * A port fills one `struct hal_ops` (function pointers + an opaque `ctx` passed back to every call) and hands it to
 * fw_core_init(). The core never touches hardware except through these members; it keeps ALL of its state in the
 * caller-allocated `struct fw_core`, so one process can run several controllers (the simulator does) by giving each
 * its own `struct fw_core` and its own `ctx`.
 *
 * Conventions used in the member documentation below:
 *   [ISR]      the core may call this member from fw_core_step_isr(), i.e. from the step-timer interrupt. It must be
 *              short, must not block and must not take locks the interrupted code could hold.
 *   [MAIN]     called only from the main loop (fw_core_init / fw_core_poll), never from an interrupt.
 *   [ANY]      may be called from both.
 *   [REQUIRED] fw_core_init() fails with FW_CORE_INIT_EBADHAL if the member is NULL.
 *   [OPTIONAL] may be NULL; the behaviour when NULL is stated.
 *
 * Interrupt priorities a port must respect (the core relies on them):
 *   1. the step timer interrupt (which calls fw_core_step_isr) has the HIGHEST priority of all interrupts that call
 *      into the core, and it is never re-entered;
 *   2. interrupts that call fw_core_link_rx() or fw_core_input_isr() have a lower priority than the step timer;
 *   3. the core's main-loop code is interrupted by both; it protects the data it shares with them with
 *      irq_save()/irq_restore() or with single-writer rules documented next to each shared field in the core.
 *
 * Levels: read_inputs() returns raw pin levels (1 = high); the core applies the configured switch polarity of the
 * limit switches (config LIMIT_ACTIVE_LOW: normally open or normally closed) and the fixed polarities documented at
 * each HAL_IN_* bit. set_output() takes the pin level for the camera trigger (config TRIGGER_ACTIVE_LOW decides);
 * for aux outputs true means "on" and for driver enables true means "enabled" — the port maps those two to its
 * board's pin polarity (relay driver, ~EN of the stepper driver), since they are properties of the board.
 */
#ifndef FILTERCAM_HAL_H
#define FILTERCAM_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Version of this contract. fw_core_init() refuses a `struct hal_ops` whose `version` differs (the port was written
 *  against another contract) and one whose `size` is smaller than the core's sizeof(struct hal_ops).
 *  Bump on any incompatible change to the members or their semantics. */
#define HAL_VERSION 1u

/** Most step/dir axes a port can offer; the core supports 2..HAL_MAX_AXES. */
#define HAL_MAX_AXES     4u
/** Auxiliary outputs (aux 0 = light-source power relay, aux 1 = filter slide, others free). */
#define HAL_MAX_AUX_OUT  4u
/** Auxiliary inputs (general purpose; the interlock has its own input). */
#define HAL_MAX_AUX_IN   2u
/** Configuration slots in flash. The core alternates between exactly two. */
#define HAL_CONFIG_SLOTS 2u

/* ---- Input bits of read_inputs() and hal_ops.inputs_present ------------------------------------------------- */
/* The limit bits equal the protocol's STATUS_RSP.limit_mask and config LIMIT_ACTIVE_LOW layout (bit 2a / 2a+1). */
/** Limit switch at the MIN end of axis a (a < HAL_MAX_AXES). The one at the homing end (min, or max with the axis
 *  flag HOME_TO_MAX) is the home switch; both act as hard limits outside homing. */
#define HAL_IN_LIMIT_MIN(a) (1u << (2u * (a)))
/** Limit switch at the MAX end of axis a. */
#define HAL_IN_LIMIT_MAX(a) (1u << (2u * (a) + 1u))
/** All limit bits of all axes. */
#define HAL_IN_LIMITS_ALL   0xFFu
/** Emergency-stop input (optional; the e-stop also exists as a protocol command). Active LOW: the button opens a
 *  normally-closed loop to ground with a pull-up, so a broken wire reads as pressed. */
#define HAL_IN_ESTOP        (1u << 8)
/** Interlock input (e.g. enclosure door). Active (closed, safe) LOW, same wiring rule as the e-stop. */
#define HAL_IN_INTERLOCK    (1u << 9)
/** Auxiliary input n (n < HAL_MAX_AUX_IN), reported as protocol inputs AUX_IN2 + n; active LOW (switch to ground). */
#define HAL_IN_AUX(n)       (1u << (10u + (n)))
/** Stepper-driver fault line (optional; all drivers' open-drain FAULT outputs wired together). Active LOW. */
#define HAL_IN_DRIVER_FAULT (1u << 12)
/** Motor supply present (optional; e.g. a divider/comparator on the motor rail). HIGH = power good. */
#define HAL_IN_POWER_GOOD   (1u << 13)

/* ---- Port capability flags (hal_ops.flags) ------------------------------------------------------------------ */
/** enter_bootloader() really reaches a DFU bootloader (protocol capability DFU_DETACH). */
#define HAL_FLAG_DFU        (1u << 0)
/** The port is a simulator, not hardware (protocol capability SIMULATED). */
#define HAL_FLAG_SIMULATED  (1u << 1)
/** flash_* store to non-volatile memory (protocol capability PERSISTENT_CONFIG); else the slots are RAM. */
#define HAL_FLAG_PERSISTENT (1u << 2)
/** The link is a UART (no packet boundaries, no session end): a partial frame with no new byte for 100 ms is
 *  discarded (PROTOCOL.md 2.3 rule 5). Without it (USB, socket) a partial frame waits for its bytes indefinitely. */
#define HAL_FLAG_UART_LINK  (1u << 3)

/* ---- Output indices of set_output() and bits of hal_ops.outputs_present --------------------------------------- */
/** The outputs a port can drive. The index is also the bit number in hal_ops.outputs_present. */
enum hal_output {
    HAL_OUT_TRIGGER = 0, /**< camera trigger */
    HAL_OUT_AUX0 = 1,    /**< aux output 0 (light-source power relay); aux n is HAL_OUT_AUX0 + n */
    HAL_OUT_ENABLE0 = 8, /**< stepper-driver enable of axis 0; axis a is HAL_OUT_ENABLE0 + a */
    HAL_OUT_COUNT = 12   /**< number of output indices (not an output) */
};

/** Result of the flash members: 0 on success, negative on failure. */
enum hal_flash_result {
    HAL_FLASH_OK = 0,
    HAL_FLASH_EIO = -1, /**< the flash controller reported an error (program/erase failed, verify failed) */
    HAL_FLASH_EARG = -2 /**< slot, offset, length or alignment out of range */
};

/** The port's side of the contract: constants describing the board plus the operations. One instance per controller;
 *  it must stay valid (and unchanged) for the lifetime of the `struct fw_core` that uses it. */
struct hal_ops {
    /* ---- identification and capabilities ---------------------------------------------------------------------- */
    /** Must be HAL_VERSION. */
    uint32_t version;
    /** Must be sizeof(struct hal_ops) as the port compiled it (lets a later core detect an older, shorter struct). */
    uint32_t size;
    /** Opaque pointer handed back as the first argument of every operation (the port's or simulator's state). */
    void *ctx;
    /** Number of step/dir axes wired, 2..HAL_MAX_AXES. */
    uint8_t axis_count;
    /** Board type reported by the protocol's identify response: an FCP_BOARD_* value (fcproto/codes.h, bits.def). */
    uint16_t board_id;
    /** Build identifier reported by identify (e.g. the first 32 bits of the git commit the image was built from). */
    uint32_t build_id;
    /** 96-bit unique id of the MCU (STM32: the UID registers at 0x1FFF7A10, RM0383 section 24.1), as three words in
     *  address order; reported by identify and used as the USB serial number by the port. */
    uint32_t board_uid[3];
    /** HAL_FLAG_* bits. */
    uint32_t flags;
    /** Bit mask of HAL_IN_* inputs that are physically present. Absent inputs are treated as inactive by the core
     *  whatever read_inputs() returns for them. An axis configured with limit switches fitted needs its homing-end
     *  switch present (HOME of it fails otherwise). */
    uint32_t inputs_present;
    /** Bit mask (1u << enum hal_output) of outputs that are present. Writes to absent outputs are never made. */
    uint32_t outputs_present;
    /** Frequency of the step timer in ticks per second, 1 MHz .. 100 MHz (the STM32 port runs TIM2 at 96 MHz).
     *  Step times are exact to one tick, so a higher frequency means less step jitter. */
    uint32_t step_timer_hz;
    /** Size of one configuration slot in bytes (>= 512 and a multiple of flash_align). */
    uint32_t config_slot_size;
    /** Program granularity: flash_program() offsets and lengths are multiples of this (1, 2, 4 or 8 bytes). */
    uint32_t flash_align;

    /* ---- step/dir/enable GPIO --------------------------------------------------------------------------------- */
    /** [ISR][REQUIRED] Emit one step pulse on every axis whose bit is set in axis_mask (bit a = axis a), all at once.
     *  The port guarantees the pulse width its stepper drivers need (e.g. >= 2 us: by a one-pulse timer, or by
     *  setting the pins here and clearing them at the next call or after a short busy-wait). The core guarantees
     *  that successive pulses of one axis are at least one configured max-rate period apart, and that set_dir()
     *  for an axis is called only while that axis is at rest, at least one step period before its next pulse. */
    void (*step)(void *ctx, uint32_t axis_mask);
    /** [MAIN][REQUIRED] Set the direction pin of `axis`: positive = true moves toward increasing position. The port
     *  may invert the pin per axis to match the wiring; the core's notion of "positive" is what it counts. */
    void (*set_dir)(void *ctx, uint8_t axis, bool positive);

    /* ---- other inputs and outputs ----------------------------------------------------------------------------- */
    /** [ANY][REQUIRED] Current raw pin levels of all inputs, HAL_IN_* bits, 1 = pin high. No debouncing (the core
     *  debounces). Called once per step interrupt while moving, so keep it to a register read or two. */
    uint32_t (*read_inputs)(void *ctx);
    /** [ANY][REQUIRED] Drive output `out` (enum hal_output): trigger = pin level, aux = on, enable = enabled. Called from the step interrupt for
     *  the camera trigger (so trigger pulse edges are timed by the step timer) and for safe-state changes. */
    void (*set_output)(void *ctx, uint8_t out, bool on);

    /* ---- step timer -------------------------------------------------------------------------------------------- */
    /** [ANY][REQUIRED] Free-running step-timer counter in ticks (step_timer_hz), wrapping modulo 2^32. */
    uint32_t (*timer_now)(void *ctx);
    /** [ANY][REQUIRED] Request ONE step interrupt (a call of fw_core_step_isr) when the counter reaches `at`
     *  (absolute tick, compared modulo 2^32: `at` is in the past when (int32_t)(at - timer_now()) <= 0, and then the
     *  interrupt must be taken as soon as possible, never lost). Replaces any earlier request. The core calls it from
     *  inside fw_core_step_isr to schedule the next step, and from the main loop (inside irq_save) to start motion.
     *  The core never asks for a time more than 2^30 ticks ahead. */
    void (*timer_arm)(void *ctx, uint32_t at);
    /** [ANY][REQUIRED] Cancel any pending step interrupt request (no fw_core_step_isr call until the next arm). */
    void (*timer_stop)(void *ctx);

    /* ---- clock ------------------------------------------------------------------------------------------------- */
    /** [ANY][REQUIRED] Monotonic device clock in microseconds since power-on, 64 bits (never wraps in practice).
     *  Must be safe against counter-overflow races when called from an interrupt (e.g. read high, low, high).
     *  The protocol's device timestamps (trigger fired, clock query) are values of this clock. */
    uint64_t (*clock_us)(void *ctx);

    /* ---- host link (USB vendor bulk pipe, UART or socket: the protocol frames are transport-independent) ----------- */
    /** [MAIN][REQUIRED] Queue up to n bytes for the host (bulk IN). Returns how many were accepted (0..n); never
     *  blocks. The core keeps what was not accepted and offers it again on a later fw_core_poll(). The port packs
     *  bytes into packets and ends a transfer with a short or zero-length packet when its queue runs empty. */
    size_t (*link_tx)(void *ctx, const uint8_t *data, size_t n);
    /** [MAIN][OPTIONAL] Called by the core (from fw_core_poll) after fw_core_link_rx() accepted fewer bytes than
     *  offered and space has become free again, so a port that NAKs its OUT endpoint can resume. NULL: the port
     *  polls fw_core_link_rx_space() itself. Host bytes arrive through fw_core_link_rx() (see fw_core.h). */
    void (*link_rx_resume)(void *ctx);

    /* ---- configuration flash (two slots; NOR semantics: erase sets all bytes to 0xFF, program clears bits) ------ */
    /** [MAIN][REQUIRED] Erase configuration slot `slot` (0 or 1). May take hundreds of milliseconds and may stall
     *  the CPU (single-bank flash); the core only calls it while no axis moves and no trigger pulse is running, and
     *  it kicks the watchdog right before. Returns enum hal_flash_result. */
    int (*flash_erase)(void *ctx, uint8_t slot);
    /** [MAIN][REQUIRED] Program `len` bytes at byte `offset` of `slot` from `data`; offset and len multiples of
     *  flash_align, target bytes erased. Returns enum hal_flash_result (the port verifies what it wrote). */
    int (*flash_program)(void *ctx, uint8_t slot, uint32_t offset, const void *data, uint32_t len);
    /** [MAIN][REQUIRED] Read `len` bytes at `offset` of `slot` into `buf`. Returns enum hal_flash_result. */
    int (*flash_read)(void *ctx, uint8_t slot, uint32_t offset, void *buf, uint32_t len);

    /* ---- critical sections -------------------------------------------------------------------------------------- */
    /** [ANY][REQUIRED] Mask every interrupt that can call into the core and return the previous mask state
     *  (PRIMASK on Cortex-M). Nests: irq_restore(irq_save()) pairs may be nested. Held for a few microseconds. */
    uint32_t (*irq_save)(void *ctx);
    /** [ANY][REQUIRED] Restore the interrupt mask state returned by the matching irq_save(). */
    void (*irq_restore)(void *ctx, uint32_t state);

    /* ---- system ------------------------------------------------------------------------------------------------- */
    /** [MAIN][OPTIONAL] Kick the hardware watchdog (IWDG). Called at least once per fw_core_poll() and before each
     *  flash erase; the port chooses a timeout longer than its slowest flash erase. NULL: no hardware watchdog. */
    void (*watchdog_kick)(void *ctx);
    /** [MAIN][REQUIRED] Reset the controller (after the protocol's reboot request was answered and sent). On hardware
     *  it does not return. A simulator may return: the core then re-initialises itself exactly as after power-on. */
    void (*reset)(void *ctx);
    /** [MAIN][REQUIRED] Enter the ROM bootloader (STM32: write the magic value to RAM, reset, jump early in reset).
     *  On hardware it does not return; a simulator may return, with the same meaning as for reset(). */
    void (*enter_bootloader)(void *ctx);
};

#ifdef __cplusplus
}
#endif

#endif /* FILTERCAM_HAL_H */
