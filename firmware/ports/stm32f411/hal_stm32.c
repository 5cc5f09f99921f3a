/* HAL contract on the STM32F411 Black Pill: every hal_ops member mapped onto the port's drivers. */
/* SPDX-License-Identifier: MIT */
#include "hal_stm32.h"

#include "boot.h"
#include "fcproto/codes.h"
#include "flash_cfg.h"
#include "irq.h"
#include "iwdg.h"
#include "memory_map.h"
#include "pins.h"
#include "regs/uid.h"
#include "timer.h"
#include "usb/dcd_otgfs.h"

#ifndef FC_BUILD_ID
#define FC_BUILD_ID 0u
#endif

/* Time the host gets to see the soft disconnect before the chip resets. */
#define HAL_DETACH_DELAY_US 20000u

static void hal_step(void *ctx, uint32_t axis_mask)
{
    (void)ctx;
    timer_step_pulse(axis_mask);
}

static void hal_set_dir(void *ctx, uint8_t axis, bool positive)
{
    (void)ctx;
    if (axis < PINS_AXES) {
        pins_dir(axis, positive != (((PINS_DIR_INVERT >> axis) & 1u) != 0u));
    }
}

static uint32_t hal_read_inputs(void *ctx)
{
    (void)ctx;
    return pins_read_inputs();
}

static void hal_set_output(void *ctx, uint8_t out, bool on)
{
    (void)ctx;
    if (out == HAL_OUT_TRIGGER) {
        pins_trigger(on);
    } else if (out >= HAL_OUT_AUX0 && out < HAL_OUT_AUX0 + PINS_AUX_COUNT) {
        pins_aux((unsigned)(out - HAL_OUT_AUX0), on);
    } else if (out >= HAL_OUT_ENABLE0 && out < HAL_OUT_ENABLE0 + PINS_AXES) {
        pins_enable((unsigned)(out - HAL_OUT_ENABLE0), on);
    }
}

static uint32_t hal_timer_now(void *ctx)
{
    (void)ctx;
    return timer_step_now();
}

static void hal_timer_arm(void *ctx, uint32_t at)
{
    (void)ctx;
    timer_step_arm(at);
}

static void hal_timer_stop(void *ctx)
{
    (void)ctx;
    timer_step_stop();
}

static uint64_t hal_clock_us(void *ctx)
{
    (void)ctx;
    return timer_us64();
}

static size_t hal_link_tx(void *ctx, const uint8_t *data, size_t n)
{
    return usbd_vendor_write((struct usbd *)ctx, data, n);
}

static void hal_link_rx_resume(void *ctx)
{
    usbd_vendor_resume((struct usbd *)ctx);
}

static int hal_flash_erase(void *ctx, uint8_t slot)
{
    (void)ctx;
    return flash_cfg_erase(slot);
}

static int hal_flash_program(void *ctx, uint8_t slot, uint32_t offset, const void *data, uint32_t len)
{
    (void)ctx;
    return flash_cfg_program(slot, offset, data, len);
}

static int hal_flash_read(void *ctx, uint8_t slot, uint32_t offset, void *buf, uint32_t len)
{
    (void)ctx;
    return flash_cfg_read(slot, offset, buf, len);
}

static uint32_t hal_irq_save(void *ctx)
{
    (void)ctx;
    return irq_save();
}

static void hal_irq_restore(void *ctx, uint32_t state)
{
    (void)ctx;
    irq_restore(state);
}

static void hal_watchdog_kick(void *ctx)
{
    (void)ctx;
    iwdg_kick();
}

/* Lets the host see the device leave before the reset, so it does not time out on a half-dead device. */
static void hal_disconnect(void)
{
    dcd_otgfs_connect(false);
    timer_delay_us(HAL_DETACH_DELAY_US);
}

static void hal_reset(void *ctx)
{
    (void)ctx;
    hal_disconnect();
    boot_system_reset();
}

static void hal_enter_bootloader(void *ctx)
{
    (void)ctx;
    pins_safe();
    hal_disconnect();
    boot_request_rom();
}

void hal_stm32_read_uid(uint32_t uid[3])
{
    for (unsigned i = 0; i < 3u; i++) {
        uid[i] = UID_BASE[i];
    }
}

void hal_stm32_init(struct hal_ops *ops, struct usbd *usb, clock_info_t clk, const uint32_t uid[3])
{
    uint32_t outputs = 1u << HAL_OUT_TRIGGER;
    for (unsigned i = 0; i < PINS_AUX_COUNT; i++) {
        outputs |= 1u << (HAL_OUT_AUX0 + i);
    }
    for (unsigned a = 0; a < PINS_AXES; a++) {
        outputs |= 1u << (HAL_OUT_ENABLE0 + a);
    }
    *ops = (struct hal_ops){
        .version = HAL_VERSION,
        .size = (uint32_t)sizeof(struct hal_ops),
        .ctx = usb,
        .axis_count = (uint8_t)PINS_AXES,
        .board_id = FCP_BOARD_STM32F411_BLACKPILL,
        .build_id = FC_BUILD_ID,
        .board_uid = {uid[0], uid[1], uid[2]},
        .flags = HAL_FLAG_DFU | HAL_FLAG_PERSISTENT,
        .inputs_present = pins_inputs_present(),
        .outputs_present = outputs,
        .step_timer_hz = clk.apb1_timer_hz,
        .config_slot_size = FC_CFG_SLOT_SIZE,
        .flash_align = FLASH_CFG_ALIGN,
        .step = hal_step,
        .set_dir = hal_set_dir,
        .read_inputs = hal_read_inputs,
        .set_output = hal_set_output,
        .timer_now = hal_timer_now,
        .timer_arm = hal_timer_arm,
        .timer_stop = hal_timer_stop,
        .clock_us = hal_clock_us,
        .link_tx = hal_link_tx,
        .link_rx_resume = hal_link_rx_resume,
        .flash_erase = hal_flash_erase,
        .flash_program = hal_flash_program,
        .flash_read = hal_flash_read,
        .irq_save = hal_irq_save,
        .irq_restore = hal_irq_restore,
        .watchdog_kick = hal_watchdog_kick,
        .reset = hal_reset,
        .enter_bootloader = hal_enter_bootloader,
    };
}
