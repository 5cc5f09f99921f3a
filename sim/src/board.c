/* board: lifetime and power of a simulated controller — boot, reset, power cut, cable, bootloader, firmware calls.
 * SPDX-License-Identifier: MIT */
#include "board.h"

#include <errno.h>
#include <string.h>

/* Outputs as after reset: every pin an input, so the trigger is inactive, aux off, drivers disabled. */
static void outputs_off(struct board *b)
{
    double mm[FCSIM_MAX_AXES];
    board_positions(b, mm);
    trigger_log_end(&b->triggers, b->clock.now_ns / 1000u, mm, b->cfg.axes);
    b->trigger_pin = b->cfg.trigger_active_low;
    if (b->aux_on) {
        b->aux_changes++;
    }
    b->aux_on = 0;
    b->enabled = 0;
    for (unsigned a = 0; a < b->cfg.axes; a++) {
        b->axis[a].enabled = false;
        b->axis[a].step_level = false;
    }
}

/* The CPU stops: no timer, no main loop, no USB; then it starts again after BOARD_BOOT_NS. */
static void restart(struct board *b)
{
    (void)flash_file_persist(&b->flash);
    board_usb_connect(b, false);
    link_faults_reset(&b->link_out);
    link_faults_reset(&b->link_in);
    outputs_off(b);
    b->timer_armed = false;
    b->primask = 0;
    b->loop_pending = false;
    b->idle_passes = 0;
    b->halt = HALT_BOOTING;
    b->halt_action = false;
    vclock_disarm(&b->clock, VCLOCK_STEP);
    vclock_disarm(&b->clock, VCLOCK_LOOP);
    vclock_arm(&b->clock, VCLOCK_CPU, b->clock.now_ns + BOARD_BOOT_NS);
}

void board_kick(struct board *b)
{
    b->loop_pending = true;
    b->idle_passes = 0;
    if (b->halt == HALT_NONE && (!b->clock.armed[VCLOCK_LOOP] || b->clock.at_ns[VCLOCK_LOOP] > b->clock.now_ns)) {
        vclock_arm(&b->clock, VCLOCK_LOOP, b->clock.now_ns);
    }
}

static void link_reset_fn(struct board *b)
{
    fw_core_link_reset(&b->core);
    fw_core_poll(&b->core);
}

void board_link_reset(struct board *b)
{
    if (b->halt != HALT_NONE) {
        return;
    }
    board_call(b, link_reset_fn); /* now, so the discard cannot reach bytes the host sends next */
    board_kick(b);
}

/* USB stack callbacks (the firmware's, as in the port's main.c). */
static size_t usb_rx(void *ctx, const uint8_t *data, size_t n)
{
    struct board *b = ctx;
    return b->halt == HALT_NONE ? fw_core_link_rx(&b->core, data, n) : 0;
}

static void usb_dfu_detach(void *ctx)
{
    ((struct board *)ctx)->detach_requested = true;
}

/* The safety channel (fcproto/usb.h): STOP/ESTOP handed to the core as the port's USB interrupt does, carried out
 * by the next main-loop pass (the caller of the control transfer runs it at once). */
static bool usb_safety(void *ctx, uint8_t request_id)
{
    struct board *b = ctx;
    if (b->halt != HALT_NONE || !fw_core_safety_request(&b->core, request_id)) {
        return false;
    }
    board_kick(b);
    return true;
}

static const uint8_t *usb_status(void *ctx, uint16_t *len)
{
    *len = FW_STATUS_PAYLOAD;
    return fw_core_status_snapshot(&((struct board *)ctx)->core);
}

/* The USB stack's RAM state as after reset; the host controller (sim_dcd) keeps its own. */
static void usb_stack_init(struct board *b)
{
    const struct usbd_app app = {b, usb_rx, usb_dfu_detach, NULL, usb_safety, usb_status};
    b->detach_requested = false; /* the bus reset of the last detach (appDETACH) must not send the new boot away */
    usbd_init(&b->usb, b->cfg.uid, &app, b->dcd, b->dcd_ctx);
}

void board_usb_connect(struct board *b, bool on)
{
    if (b->usb_attached == on) {
        return;
    }
    b->usb_attached = on;
    if (on) {
        b->usb_generation++;
    }
    b->dcd->connect(b->dcd_ctx, on);
}

static void init_fn(struct board *b)
{
    memset(&b->core, 0, sizeof b->core);
    b->init_rc = fw_core_init(&b->core, &b->hal);
}

/* VCLOCK_CPU while booting: the reset vector has run; the firmware initialises, then USB connects. */
static void boot(struct board *b)
{
    b->boot_ns = b->clock.now_ns;
    b->boots++;
    b->halt = HALT_NONE;
    board_call(b, init_fn);
    if (b->halt != HALT_NONE) {
        return; /* cut during init */
    }
    if (b->init_rc != FW_CORE_INIT_OK) {
        b->halt = HALT_BOOTLOADER; /* nothing runs; the device never enumerates */
        return;
    }
    usb_stack_init(b);
    if (b->cable) {
        board_usb_connect(b, true);
    }
    board_kick(b);
}

void board_cpu_event(struct board *b)
{
    if (b->halt == HALT_BOOTING) {
        vclock_disarm(&b->clock, VCLOCK_CPU);
        boot(b);
        return;
    }
    if (!b->halt_action) {
        vclock_disarm(&b->clock, VCLOCK_CPU);
    } else {
        board_check_halt(b);
    }
}

void board_call(struct board *b, void (*fn)(struct board *b))
{
    if (b->in_core) { /* never nested in practice; run without a second escape point */
        fn(b);
        return;
    }
    if (setjmp(b->abort_jb) == 0) {
        b->in_core = true;
        fn(b);
    }
    b->in_core = false;
    if (b->power_cut) {
        b->power_cut = false;
        restart(b);
    }
    if (b->flash.dirty && flash_file_persist(&b->flash) != FLASH_FILE_OK) {
        b->persist_errors++;
    }
}

void board_power_cycle(struct board *b)
{
    restart(b);
}

void board_reset(struct board *b)
{
    restart(b);
}

void board_unplug(struct board *b)
{
    b->cable = false;
    board_usb_connect(b, false);
    link_faults_reset(&b->link_out);
    link_faults_reset(&b->link_in);
}

void board_replug(struct board *b)
{
    if (b->cable) {
        return;
    }
    b->cable = true;
    if (b->halt == HALT_NONE) {
        board_usb_connect(b, true);
        board_link_reset(b);
    }
}

void board_detach_to_bootloader(struct board *b)
{
    b->halt = HALT_BOOTLOADER;
    b->halt_action = true;
    vclock_arm(&b->clock, VCLOCK_CPU, b->clock.now_ns);
    board_check_halt(b);
}

void board_check_halt(struct board *b)
{
    if (!b->halt_action) {
        return;
    }
    bool drained = usbd_vendor_drained(&b->usb);
    if (!drained && b->clock.now_ns < b->clock.at_ns[VCLOCK_CPU]) {
        return;
    }
    b->halt_action = false;
    vclock_disarm(&b->clock, VCLOCK_CPU);
    if (b->halt == HALT_RESET) {
        restart(b);
        return;
    }
    /* The ROM bootloader: the application is gone until the next reset or power cycle. */
    (void)flash_file_persist(&b->flash);
    board_usb_connect(b, false);
    outputs_off(b);
    b->timer_armed = false;
    vclock_disarm(&b->clock, VCLOCK_STEP);
    vclock_disarm(&b->clock, VCLOCK_LOOP);
}

void board_input_changed(struct board *b)
{
    b->settle_until_ns = b->clock.now_ns + BOARD_SETTLE_NS;
    b->input_isr = true;
    board_kick(b);
}

static int flash_status(int rc)
{
    if (rc == FLASH_FILE_ERANGE) {
        return FC_ERR_FORMAT;
    }
    return FC_ERR_IO;
}

int board_init(struct board *b, const struct fcsim_config *cfg, const struct dcd_ops *dcd, void *dcd_ctx)
{
    memset(b, 0, sizeof *b);
    b->dcd = dcd;
    b->dcd_ctx = dcd_ctx;
    b->cfg = *cfg;
    b->cfg.flash_path = NULL;
    b->cfg.faults = NULL;
    vclock_init(&b->clock, cfg->clock == FCSIM_CLOCK_REALTIME);
    sim_prng_seed(&b->prng, cfg->seed);
    for (unsigned a = 0; a < cfg->axes; a++) {
        motor_init(&b->axis[a], &cfg->axis[a]);
        for (unsigned e = 0; e < 2; e++) {
            limit_switch_init(&b->sw[a][e], &cfg->axis[a].limit[e], (enum fcsim_end)e, cfg->axis[a].steps_per_mm,
                              b->axis[a].steps, sim_prng_mix(cfg->seed * 8u + a * 2u + e));
        }
    }
    b->inputs = cfg->inputs;
    b->trigger_pin = cfg->trigger_active_low;
    int rc = flash_file_open(&b->flash, cfg->flash_path, HAL_CONFIG_SLOTS, hal_sim_slot_size());
    if (rc != FLASH_FILE_OK) {
        return flash_status(rc);
    }
    if (!trigger_log_init(&b->triggers)) {
        (void)flash_file_close(&b->flash);
        return FC_ERR_NO_MEMORY;
    }
    if (!b->dcd) { /* the in-process host, unless fcsim_create_on() gave a controller */
        b->dcd = &sim_dcd_ops;
        b->dcd_ctx = &b->host;
    }
    sim_dcd_init(&b->host, &b->usb);
    usb_stack_init(b);
    uint8_t desc[FCP_USB_SERIAL_DESC_LEN];
    size_t n = fcp_usb_serial_desc(cfg->uid, desc, sizeof desc);
    for (size_t i = 0; i < FCP_USB_SERIAL_DIGITS && 2 + 2 * i < n; i++) {
        b->serial[i] = (char)desc[2 + 2 * i];
    }
    hal_sim_setup(b);
    b->cable = true;
    restart(b);
    vclock_arm(&b->clock, VCLOCK_CPU, b->clock.now_ns); /* the first boot at virtual time 0 */
    return FC_OK;
}

void board_free(struct board *b)
{
    int saved = errno;
    (void)flash_file_close(&b->flash);
    trigger_log_free(&b->triggers);
    errno = saved;
}
