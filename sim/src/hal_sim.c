/* hal_sim: the simulated board behind struct hal_ops — step/dir into steppers, switches and inputs into pin levels,
 * the step timer on the virtual clock, link bytes into the USB endpoint, flash slots into the flash file.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "board.h"

#define NS_PER_S    1000000000u
#define SLOT_SIZE   16384u /* one 16 KiB sector of the STM32F411 per slot */
#define FLASH_ALIGN 4u

static struct board *M(void *ctx)
{
    return (struct board *)ctx;
}

uint64_t hal_sim_ticks(const struct board *m)
{
    uint64_t ns = m->clock.now_ns - m->boot_ns, hz = m->cfg.step_timer_hz;
    return (ns / NS_PER_S) * hz + (ns % NS_PER_S) * hz / NS_PER_S;
}

uint64_t hal_sim_tick_ns(const struct board *m, uint64_t tick)
{
    uint64_t hz = m->cfg.step_timer_hz;
    return m->boot_ns + (tick / hz) * NS_PER_S + ((tick % hz) * NS_PER_S + hz - 1) / hz;
}

static void h_step(void *ctx, uint32_t axis_mask)
{
    struct board *m = M(ctx);
    for (unsigned a = 0; a < m->cfg.axes; a++) {
        if (!(axis_mask & (1u << a))) {
            continue;
        }
        if (!motor_pulse(&m->axis[a], &m->prng)) {
            continue;
        }
        for (unsigned e = 0; e < 2; e++) {
            (void)limit_switch_update(&m->sw[a][e], m->axis[a].steps, m->clock.now_ns);
        }
    }
}

static void h_set_dir(void *ctx, uint8_t axis, bool positive)
{
    struct board *m = M(ctx);
    if (axis < m->cfg.axes) {
        m->axis[axis].dir = positive;
    }
}

static uint32_t h_read_inputs(void *ctx)
{
    return board_pins(M(ctx));
}

static void h_set_output(void *ctx, uint8_t out, bool on)
{
    struct board *m = M(ctx);
    if (out == HAL_OUT_TRIGGER) {
        double mm[FCSIM_MAX_AXES];
        board_positions(m, mm);
        m->trigger_pin = on;
        bool active = on != m->cfg.trigger_active_low;
        uint64_t now_us = m->clock.now_ns / 1000u;
        if (active) {
            trigger_log_start(&m->triggers, now_us, board_device_us(m), mm, m->cfg.axes);
        } else {
            trigger_log_end(&m->triggers, now_us, mm, m->cfg.axes);
        }
    } else if (out >= HAL_OUT_AUX0 && out < HAL_OUT_AUX0 + HAL_MAX_AUX_OUT) {
        uint32_t bit = 1u << (out - HAL_OUT_AUX0);
        uint32_t next = on ? m->aux_on | bit : m->aux_on & ~bit;
        if (next != m->aux_on) {
            m->aux_changes++;
        }
        m->aux_on = next;
    } else if (out >= HAL_OUT_ENABLE0 && out < HAL_OUT_ENABLE0 + m->cfg.axes) {
        unsigned a = out - HAL_OUT_ENABLE0;
        m->axis[a].enabled = on;
        m->enabled = on ? m->enabled | (1u << a) : m->enabled & ~(1u << a);
    }
}

static uint32_t h_timer_now(void *ctx)
{
    return (uint32_t)hal_sim_ticks(M(ctx));
}

static void h_timer_arm(void *ctx, uint32_t at)
{
    struct board *m = M(ctx);
    uint64_t now = hal_sim_ticks(m);
    int32_t d = (int32_t)(at - (uint32_t)now);
    m->timer_armed = true;
    m->timer_at_tick = d <= 0 ? now : now + (uint64_t)d;
    vclock_arm(&m->clock, VCLOCK_STEP, d <= 0 ? m->clock.now_ns : hal_sim_tick_ns(m, m->timer_at_tick));
}

static void h_timer_stop(void *ctx)
{
    struct board *m = M(ctx);
    m->timer_armed = false;
    vclock_disarm(&m->clock, VCLOCK_STEP);
}

static uint64_t h_clock_us(void *ctx)
{
    return board_device_us(M(ctx));
}

static void to_fifo(void *arg, const uint8_t *data, size_t n)
{
    struct board *m = arg;
    size_t took = usbd_vendor_write(&m->usb, data, n); /* h_link_tx made sure all of it fits */
    m->in_produced += took;
}

static size_t h_link_tx(void *ctx, const uint8_t *data, size_t n)
{
    struct board *m = M(ctx);
    if (!m->usb_attached || m->usb.configuration == 0) {
        return n; /* nobody listens: the bytes are lost */
    }
    size_t space = usbd_vendor_space(&m->usb);
    space = space > m->link_in.n ? space - m->link_in.n : 0;
    if (n > space) {
        n = space;
    }
    link_faults_feed(&m->link_in, &m->prng, data, n, to_fifo, m);
    return n;
}

/* The firmware took bytes it had refused: the stack offers the rest of the packet again and re-arms bulk OUT. */
static void h_link_rx_resume(void *ctx)
{
    usbd_vendor_resume(&M(ctx)->usb);
}

/* A power cut inside firmware code: leave it at once, as the CPU would. */
static void cut(struct board *m)
{
    m->power_cut = true;
    if (m->in_core) {
        longjmp(m->abort_jb, 1);
    }
}

static int h_flash_erase(void *ctx, uint8_t slot)
{
    struct board *m = M(ctx);
    if (slot >= HAL_CONFIG_SLOTS) {
        return HAL_FLASH_EARG;
    }
    vclock_set(&m->clock, m->clock.now_ns + BOARD_ERASE_NS); /* single-bank flash: the CPU stalls */
    int rc = flash_file_erase(&m->flash, slot);
    if (rc == FLASH_FILE_CUT) {
        cut(m);
    }
    return rc == FLASH_FILE_OK ? HAL_FLASH_OK : HAL_FLASH_EIO;
}

static int h_flash_program(void *ctx, uint8_t slot, uint32_t offset, const void *data, uint32_t len)
{
    struct board *m = M(ctx);
    if (slot >= HAL_CONFIG_SLOTS || offset % FLASH_ALIGN || len % FLASH_ALIGN || offset > SLOT_SIZE ||
        len > SLOT_SIZE - offset) {
        return HAL_FLASH_EARG;
    }
    vclock_set(&m->clock, m->clock.now_ns + (uint64_t)(len / FLASH_ALIGN) * BOARD_PROGRAM_WORD_NS);
    int rc = flash_file_program(&m->flash, slot, offset, data, len);
    if (rc == FLASH_FILE_CUT) {
        cut(m);
    }
    if (rc != FLASH_FILE_OK) {
        return HAL_FLASH_EIO;
    }
    uint8_t back[256];
    for (uint32_t done = 0; done < len; done += sizeof back) { /* verify, as the port does */
        uint32_t n = len - done < sizeof back ? len - done : (uint32_t)sizeof back;
        if (flash_file_read(&m->flash, slot, offset + done, back, n) != FLASH_FILE_OK ||
            memcmp(back, (const uint8_t *)data + done, n) != 0) {
            return HAL_FLASH_EIO;
        }
    }
    return HAL_FLASH_OK;
}

static int h_flash_read(void *ctx, uint8_t slot, uint32_t offset, void *buf, uint32_t len)
{
    struct board *m = M(ctx);
    if (slot >= HAL_CONFIG_SLOTS) {
        return HAL_FLASH_EARG;
    }
    return flash_file_read(&m->flash, slot, offset, buf, len) == FLASH_FILE_OK ? HAL_FLASH_OK : HAL_FLASH_EARG;
}

static uint32_t h_irq_save(void *ctx)
{
    struct board *m = M(ctx);
    uint32_t prev = m->primask;
    m->primask = 1;
    return prev;
}

static void h_irq_restore(void *ctx, uint32_t state)
{
    M(ctx)->primask = state ? 1u : 0u;
}

static void h_watchdog_kick(void *ctx)
{
    M(ctx)->watchdog_kicks++;
}

/* The firmware asks for a reset or the bootloader: on hardware the call does not return. The CPU stops running
 * firmware now; the reset itself happens once the host has read what was queued (board_check_halt). */
static void request_halt(struct board *m, enum board_halt h)
{
    m->halt = h;
    m->halt_action = true;
    m->timer_armed = false;
    vclock_disarm(&m->clock, VCLOCK_STEP);
    vclock_arm(&m->clock, VCLOCK_CPU, m->clock.now_ns + BOARD_DRAIN_NS);
    if (m->in_core) {
        longjmp(m->abort_jb, 1);
    }
}

static void h_reset(void *ctx)
{
    request_halt(M(ctx), HALT_RESET);
}

static void h_enter_bootloader(void *ctx)
{
    request_halt(M(ctx), HALT_BOOTLOADER);
}

void hal_sim_setup(struct board *m)
{
    uint32_t inputs =
        HAL_IN_ESTOP | HAL_IN_INTERLOCK | HAL_IN_AUX(0) | HAL_IN_AUX(1) | HAL_IN_DRIVER_FAULT | HAL_IN_POWER_GOOD;
    uint32_t outputs = 1u << HAL_OUT_TRIGGER;
    for (unsigned n = 0; n < HAL_MAX_AUX_OUT; n++) {
        outputs |= 1u << (HAL_OUT_AUX0 + n);
    }
    for (unsigned a = 0; a < m->cfg.axes; a++) {
        outputs |= 1u << (HAL_OUT_ENABLE0 + a);
        if (m->cfg.axis[a].limit[FCSIM_END_MIN].present) {
            inputs |= HAL_IN_LIMIT_MIN(a);
        }
        if (m->cfg.axis[a].limit[FCSIM_END_MAX].present) {
            inputs |= HAL_IN_LIMIT_MAX(a);
        }
    }
    m->hal = (struct hal_ops){
        .version = HAL_VERSION,
        .size = sizeof(struct hal_ops),
        .ctx = m,
        .axis_count = (uint8_t)m->cfg.axes,
        .board_id = FCP_BOARD_SIMULATOR,
        .build_id = 0x51A10001u,
        .board_uid = {m->cfg.uid[0], m->cfg.uid[1], m->cfg.uid[2]},
        .flags = HAL_FLAG_SIMULATED | HAL_FLAG_DFU | (m->flash.path ? HAL_FLAG_PERSISTENT : 0u),
        .inputs_present = inputs,
        .outputs_present = outputs,
        .step_timer_hz = m->cfg.step_timer_hz,
        .config_slot_size = SLOT_SIZE,
        .flash_align = FLASH_ALIGN,
        .step = h_step,
        .set_dir = h_set_dir,
        .read_inputs = h_read_inputs,
        .set_output = h_set_output,
        .timer_now = h_timer_now,
        .timer_arm = h_timer_arm,
        .timer_stop = h_timer_stop,
        .clock_us = h_clock_us,
        .link_tx = h_link_tx,
        .link_rx_resume = h_link_rx_resume,
        .flash_erase = h_flash_erase,
        .flash_program = h_flash_program,
        .flash_read = h_flash_read,
        .irq_save = h_irq_save,
        .irq_restore = h_irq_restore,
        .watchdog_kick = h_watchdog_kick,
        .reset = h_reset,
        .enter_bootloader = h_enter_bootloader,
    };
}

uint32_t hal_sim_slot_size(void)
{
    return SLOT_SIZE;
}
