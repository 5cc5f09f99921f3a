/* Firmware entry: clocks, safe pins, watchdog, timers, the core, then USB; the main loop polls the core. */
/* SPDX-License-Identifier: MIT */
#include <stdbool.h>

#include "clock.h"
#include "fault.h"
#include "fwcore/core.h"
#include "hal_stm32.h"
#include "iwdg.h"
#include "pins.h"
#include "timer.h"
#include "usb/dcd_otgfs.h"
#include "usb/usbd.h"

_Static_assert(FC_FW_VERSION_MAJOR == FW_VERSION_MAJOR && FC_FW_VERSION_MINOR == FW_VERSION_MINOR &&
                   FC_FW_VERSION_PATCH == FW_VERSION_PATCH,
               "the image header (project version) and IDENTIFY (fwcore/core.h) must report the same version");

#define LED_BLINK_US 100000u /* fast blink: no crystal, so no USB */

static struct fw_core core;
static struct usbd usb;
static struct hal_ops ops;
/* Set by the USB interrupt (DFU_DETACH done), acted on by the main loop. */
static volatile bool detach_requested;

static void on_step(void *arg)
{
    fw_core_step_isr((struct fw_core *)arg);
}

static size_t on_rx(void *ctx, const uint8_t *data, size_t n)
{
    return fw_core_link_rx((struct fw_core *)ctx, data, n);
}

static void on_detach(void *ctx)
{
    (void)ctx;
    detach_requested = true;
}

static void on_configured(void *ctx, bool on)
{
    (void)on;
    fw_core_link_reset((struct fw_core *)ctx); /* a new host session starts with a clean decoder */
}

static bool on_safety(void *ctx, uint8_t request_id)
{
    return fw_core_safety_request((struct fw_core *)ctx, request_id);
}

static const uint8_t *on_status(void *ctx, uint16_t *len)
{
    *len = FW_STATUS_PAYLOAD;
    return fw_core_status_snapshot((struct fw_core *)ctx);
}

int main(void)
{
    clock_info_t clk = clock_init();
    pins_init();
    iwdg_start();
    timer_init(clk, on_step, &core);
    uint32_t uid[3];
    hal_stm32_read_uid(uid);
    hal_stm32_init(&ops, &usb, clk, uid);
    if (fw_core_init(&core, &ops) != FW_CORE_INIT_OK) {
        fault_reset(FAULT_CORE_INIT);
    }
    const struct usbd_app app = {&core, on_rx, on_detach, on_configured, on_safety, on_status};
    usbd_init(&usb, ops.board_uid, &app, &dcd_otgfs_ops, NULL);
    bool usb_up = clk.usb_ok && dcd_otgfs_init(&usb);

    for (;;) {
        fw_core_poll(&core);
        if (detach_requested) {
            /* DFU_DETACH: the ROM bootloader takes over; motors off first (position is lost anyway). */
            ops.enter_bootloader(ops.ctx);
        }
        if (usb_up) {
            pins_led(usb.configuration != 0u);
        } else {
            pins_led((int)((timer_us64() / LED_BLINK_US) & 1u));
        }
    }
}
