/* board: one simulated controller board — the firmware core, its simulated HAL, mechanics, flash, and the firmware's
 * own USB device stack (firmware/usb) on the simulator's in-process host controller (sim_dcd).
 * SPDX-License-Identifier: MIT
 *
 * Internal to fcsim (the public, locked API is sim.c). Time is virtual nanoseconds (vclock.h). The firmware runs
 * only inside board_* calls: the main loop (fw_core_poll) at VCLOCK_LOOP events, the step interrupt
 * (fw_core_step_isr) at VCLOCK_STEP events, host bytes through fw_core_link_rx as they arrive. An interrupt never
 * preempts the main loop in the middle of a call: that is one of the interleavings real hardware allows. */
#ifndef FCSIM_BOARD_H
#define FCSIM_BOARD_H

#include <setjmp.h>
#include <stdbool.h>
#include <stdint.h>

#include "fcsim/sim.h"
#include "flash_file.h"
#include "fwcore/core.h"
#include "hal.h"
#include "limit_switch.h"
#include "link_faults.h"
#include "motor.h"
#include "sim_dcd.h"
#include "sim_prng.h"
#include "trigger_log.h"
#include "usb/usbd.h"
#include "vclock.h"

#define BOARD_MAX_SCHEDULED   64u
/** Virtual time the CPU needs from power-on (or reset) to running fw_core_init, and to re-attaching USB. */
#define BOARD_BOOT_NS         2000000u
/** Longest the CPU waits for the host to read the last answer before a requested reset/detach happens anyway. */
#define BOARD_DRAIN_NS        50000000u
/** Typical STM32F411 flash timings (datasheet: 16 KiB sector erase, 32-bit word program). */
#define BOARD_ERASE_NS        250000000u
#define BOARD_PROGRAM_WORD_NS 16000u
/** After an input changes from outside, deadlines of the firmware within this time are waited for even in fast
 *  mode (its debounce), so an e-stop press or interlock opening takes effect without an explicit advance. */
#define BOARD_SETTLE_NS       100000000u

/** Why the CPU stopped running the firmware. */
enum board_halt {
    HALT_NONE = 0,   /**< running */
    HALT_BOOTING,    /**< powered, starting up: fw_core_init runs at the VCLOCK_CPU event */
    HALT_RESET,      /**< the firmware asked for a reset: happens once the host read the answer (or drain timeout) */
    HALT_BOOTLOADER, /**< the firmware asked for the bootloader (likewise), or it is running now */
};

/** One controller. */
struct board {
    struct fcsim_config cfg; /**< copy (strings not kept) */
    struct vclock clock;
    struct sim_prng prng;
    struct motor axis[FCSIM_MAX_AXES];
    struct limit_switch sw[FCSIM_MAX_AXES][2];
    struct flash_file flash;
    struct usbd usb;           /**< the firmware's USB stack */
    struct sim_dcd host;       /**< the in-process host controller and bus (unused with an external dcd) */
    const struct dcd_ops *dcd; /**< the controller the stack runs on: &sim_dcd_ops or an external one */
    void *dcd_ctx;
    bool usb_attached;       /**< connected to the bus (the host sees the device) */
    uint32_t usb_generation; /**< +1 per connection */
    char serial[FCP_USB_SERIAL_DIGITS + 1];
    bool detach_requested; /**< DFU_DETACH completed: the board leaves for its bootloader */
    struct link_faults link_out, link_in;
    struct trigger_log triggers;

    /* board I/O */
    uint32_t inputs; /**< FCSIM_IN_* bits that are true */
    bool trigger_pin;
    uint32_t aux_on, enabled, aux_changes;

    /* CPU */
    struct fw_core core;
    struct hal_ops hal;
    enum board_halt halt;
    bool cable;               /**< USB cable plugged in (unplug fault) */
    uint64_t settle_until_ns; /**< after an external input change: let the firmware's debounce run */
    bool in_core;             /**< executing firmware code (an abort is possible) */
    jmp_buf abort_jb;         /**< where a power cut inside firmware code returns to */
    bool power_cut;           /**< set by the flash when the armed cut point is reached */
    uint64_t boot_ns;         /**< virtual time of the last power-on / reset: device clock origin */
    bool halt_action;         /**< HALT_RESET / BOOTLOADER requested and not yet carried out */
    uint32_t primask;         /**< interrupts masked (irq_save) */
    bool loop_pending;        /**< something happened that the main loop must see (input, interrupt) */
    uint32_t idle_passes;     /**< consecutive main-loop passes after which fw_core_idle() said idle */
    uint32_t same_instant;    /**< interrupts taken at the current instant (runaway guard) */
    uint64_t in_produced;     /**< bulk IN bytes the firmware queued since creation */
    uint64_t watchdog_kicks;
    uint64_t masked_isr;     /**< step interrupts that found interrupts masked (deferred) */
    int init_rc;             /**< result of the last fw_core_init */
    bool input_isr;          /**< an input changed: call fw_core_input_isr before the next poll */
    uint64_t persist_errors; /**< flash image writes that failed (disk full …) */
    bool timer_armed;
    uint64_t timer_at_tick; /**< absolute tick (since boot) of the armed step interrupt */
    uint32_t boots;

    /* scheduled faults, sorted by time */
    struct fcsim_fault sched[BOARD_MAX_SCHEDULED];
    size_t n_sched;
};

/* board.c — lifetime, power, CPU state */
/** Set up from cfg (validated by the caller) with the USB stack on controller dcd (NULL: the in-process host) and
 *  power on: the first boot is due at the current instant; the caller runs the event loop to it (board_run_to) and
 *  then finds the firmware's fw_core_init result in init_rc (board_free on failure).
 *  Errors: FC_ERR_NO_MEMORY, FC_ERR_FORMAT / FC_ERR_IO (flash file). */
int board_init(struct board *b, const struct fcsim_config *cfg, const struct dcd_ops *dcd, void *dcd_ctx);
/** Connect the USB device to the bus or leave it (cable, boot, reset, bootloader). */
void board_usb_connect(struct board *b, bool on);
/** True when the stack runs on the in-process host controller (the fcsim_bulk_* / fcsim_control path). */
static inline bool board_inproc_usb(const struct board *b)
{
    return b->dcd == &sim_dcd_ops;
}
/** Free resources (flash persisted). */
void board_free(struct board *b);
/** Power fails now and comes back: RAM and outputs lost, head stays, flash kept; boots after BOARD_BOOT_NS. */
void board_power_cycle(struct board *b);
/** MCU reset (reset fault): the same restart, without the supply dropping. */
void board_reset(struct board *b);
/** USB cable out / in (the firmware keeps running). */
void board_unplug(struct board *b);
void board_replug(struct board *b);
/** DFU_DETACH was received on endpoint 0: the device leaves for its bootloader now. */
void board_detach_to_bootloader(struct board *b);
/** The VCLOCK_CPU event: finish booting (fw_core_init, USB attach) or carry out a requested halt. */
void board_cpu_event(struct board *b);
/** Carry out a requested reset / bootloader entry once the host has read the queued answer or time ran out. */
void board_check_halt(struct board *b);
/** Call into the firmware: fn(b) with the power-cut escape set up; handles a cut or halt that happened inside. */
void board_call(struct board *b, void (*fn)(struct board *b));
/** An input or switch changed from outside: let the firmware see it (input interrupt, debounce time). */
void board_input_changed(struct board *b);
/** Something external happened (host bytes, input): the main loop runs at the current instant. */
void board_kick(struct board *b);
/** The USB link was reset (re-enumeration, SET_CONFIGURATION): fw_core_link_reset and a main-loop pass now. */
void board_link_reset(struct board *b);

/* board_io.c — readings of the pins and mechanics (a leaf) */
/** Physical position of every axis in mm. */
void board_positions(const struct board *b, double mm[FCSIM_MAX_AXES]);
/** Device clock (µs since the last power-on). */
uint64_t board_device_us(const struct board *b);
/** Current raw input pin levels (HAL_IN_* bits). */
uint32_t board_pins(const struct board *b);

/* board_run.c — the event loop */
/** Process every event up to virtual time `until_ns` (inclusive), then set the clock to it. */
void board_run_to(struct board *b, uint64_t until_ns);
/** Fast mode: process events while busy, at most until `limit_ns` (the clock then stands at limit_ns);
 *  stop early when the firmware queues new bulk IN bytes if `stop_on_output`. Returns true if it became idle. */
bool board_run_busy(struct board *b, uint64_t limit_ns, bool stop_on_output);
/** True while time must pass for something (stepping, settling, boot, debounce, a pending reset…). */
bool board_busy(struct board *b);
/** Deliver bulk OUT bytes waiting in the endpoint buffer to the firmware (as far as it accepts them). */
void board_deliver_out(struct board *b);

/* board_faults.c — fault injection */
/** Check a fault (axis, probabilities, kind); FC_OK or FC_ERR_INVALID_ARGUMENT / FC_ERR_RANGE. */
int board_check_fault(const struct board *b, const struct fcsim_fault *f);
/** Apply a checked fault now, or schedule it if its time is in the future. FC_ERR_NO_MEMORY if the schedule is full. */
int board_inject(struct board *b, const struct fcsim_fault *f);
/** Apply every scheduled fault due at or before now. */
void board_apply_due(struct board *b);

/* hal_sim.c — the HAL the firmware sees */
/** Fill b->hal for this board. */
void hal_sim_setup(struct board *m);
/** Step timer ticks since boot at virtual time now. */
uint64_t hal_sim_ticks(const struct board *m);
/** Virtual ns at which absolute tick `tick` (since boot) starts. */
uint64_t hal_sim_tick_ns(const struct board *m, uint64_t tick);
/** Bytes per configuration slot. */
uint32_t hal_sim_slot_size(void);

#endif
