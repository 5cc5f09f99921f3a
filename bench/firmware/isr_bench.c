/* isr_bench.c — bench HAL (register-sized operations), scenario setup through protocol frames, the measured ISR.
 * SPDX-License-Identifier: MIT */
#include "isr_bench.h"

#include <string.h>

#include "fcproto/messages.h"

static struct bench *B(void *ctx)
{
    return ctx;
}

/* The HAL members used by the interrupt cost what a register access costs on the target. */
static void h_step(void *ctx, uint32_t mask)
{
    struct bench *b = B(ctx);
    b->pins ^= mask;
    b->steps += (uint64_t)((mask & 1u) + ((mask >> 1) & 1u) + ((mask >> 2) & 1u) + ((mask >> 3) & 1u));
}
static uint32_t h_read_inputs(void *ctx)
{
    return B(ctx)->inputs;
}
static uint32_t h_timer_now(void *ctx)
{
    return B(ctx)->now;
}
static void h_timer_arm(void *ctx, uint32_t at)
{
    B(ctx)->armed_at = at;
    B(ctx)->armed = true;
}
static void h_timer_stop(void *ctx)
{
    B(ctx)->armed = false;
}
static uint64_t h_clock_us(void *ctx)
{
    return B(ctx)->now / 96u;
}
static void h_set_dir(void *ctx, uint8_t axis, bool positive)
{
    (void)ctx, (void)axis, (void)positive;
}
static void h_set_output(void *ctx, uint8_t out, bool on)
{
    (void)ctx, (void)out, (void)on;
}
static size_t h_link_tx(void *ctx, const uint8_t *data, size_t n)
{
    B(ctx)->tx_sink ^= n ? data[0] : 0u;
    return n;
}
static int h_flash_erase(void *ctx, uint8_t slot)
{
    memset(B(ctx)->flash[slot], 0xFF, sizeof B(ctx)->flash[slot]);
    return HAL_FLASH_OK;
}
static int h_flash_program(void *ctx, uint8_t slot, uint32_t off, const void *data, uint32_t len)
{
    memcpy(B(ctx)->flash[slot] + off, data, len);
    return HAL_FLASH_OK;
}
static int h_flash_read(void *ctx, uint8_t slot, uint32_t off, void *buf, uint32_t len)
{
    memcpy(buf, B(ctx)->flash[slot] + off, len);
    return HAL_FLASH_OK;
}
static uint32_t h_irq_save(void *ctx)
{
    return (void)ctx, 0u;
}
static void h_irq_restore(void *ctx, uint32_t s)
{
    (void)ctx, (void)s;
}
static void h_nothing(void *ctx)
{
    (void)ctx;
}

/* Encode request m, hand it to the core and poll until it is answered (the bench ignores the answer's bytes
 * except for the acceptance check through the core's state). */
static void request(struct bench *b, fcp_msg_t *m, uint16_t seq)
{
    uint8_t frame[FCP_MAX_FRAME];
    size_t len = 0;
    m->seq = seq;
    if (fcp_msg_encode(m, frame, sizeof frame, &len, NULL) == FCP_ERR_OK) {
        (void)fw_core_link_rx(&b->core, frame, len);
    }
    for (int i = 0; i < 4; i++) {
        fw_core_poll(&b->core);
    }
}

bool bench_setup(struct bench *b, enum bench_scenario scenario, uint32_t scale)
{
    memset(b, 0, sizeof *b);
    memset(b->flash, 0xFF, sizeof b->flash);
    struct hal_ops *o = &b->ops;
    o->version = HAL_VERSION;
    o->size = sizeof *o;
    o->ctx = b;
    o->axis_count = 3;
    o->inputs_present = HAL_IN_ESTOP | HAL_IN_LIMITS_ALL;
    o->outputs_present = 1u << HAL_OUT_TRIGGER;
    o->step_timer_hz = 96000000u;
    o->config_slot_size = 512;
    o->flash_align = 4;
    o->step = h_step;
    o->set_dir = h_set_dir;
    o->read_inputs = h_read_inputs;
    o->set_output = h_set_output;
    o->timer_now = h_timer_now;
    o->timer_arm = h_timer_arm;
    o->timer_stop = h_timer_stop;
    o->clock_us = h_clock_us;
    o->link_tx = h_link_tx;
    o->flash_erase = h_flash_erase;
    o->flash_program = h_flash_program;
    o->flash_read = h_flash_read;
    o->irq_save = h_irq_save;
    o->irq_restore = h_irq_restore;
    o->reset = h_nothing;
    o->enter_bootloader = h_nothing;
    b->inputs = HAL_IN_ESTOP; /* e-stop released (HIGH); limit switches open */
    if (fw_core_init(&b->core, o) != FW_CORE_INIT_OK) {
        return false;
    }
    /* 1000 steps/mm, 50 mm/s = 50 kHz = FW_MAX_STEP_RATE per axis, 500 mm/s^2: 100 ms ramps of 2500 steps.
       No limit switches are fitted, so HOME declares the position; the interrupt samples the inputs and tests
       them against its halt mask on every call all the same, so the cost is that of a gantry with switches. */
    uint16_t seq = 1;
    for (uint8_t a = 0; a < 3; a++) {
        fcp_msg_t m;
        fcp_msg_init(&m, FCP_MSG_CONFIGURE_AXIS, 0);
        fcp_configure_axis_msg_t *c = &m.u.configure_axis;
        c->axis = a;
        c->steps_per_mm_milli = 1000000;
        c->travel_min_um = 0;
        c->travel_max_um = 300000;
        c->max_velocity_um_s = 50000;
        c->max_accel_um_s2 = 500000;
        c->home_fast_um_s = 20000;
        c->home_slow_um_s = 2000;
        c->home_backoff_um = 2000;
        request(b, &m, seq++);
    }
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_HOME, 0);
    m.u.home.axis_mask = 7;
    request(b, &m, seq++);
    if (fw_core_state(&b->core) != FCP_STATE_IDLE) {
        return false;
    }
    fcp_msg_init(&m, FCP_MSG_MOVE, 0);
    m.u.move.move_id = 1;
    m.u.move.axis_mask = 7;
    for (unsigned a = 0; a < 3; a++) {
        uint32_t um = scenario == BENCH_STAGGERED ? 240000u - 6000u * a : 240000u;
        m.u.move.target_um[a] = (int32_t)(um / scale);
    }
    request(b, &m, seq++);
    return fw_core_state(&b->core) == FCP_STATE_MOVING && b->armed;
}

bool bench_running(const struct bench *b)
{
    return b->armed;
}

void bench_advance(struct bench *b)
{
    b->now = b->armed_at;
    b->armed = false;
}

__attribute__((noinline)) void bench_isr(struct bench *b)
{
    b->isr_calls++;
    fw_core_step_isr(&b->core);
}

__attribute__((noinline)) void bench_isr_baseline(struct bench *b)
{
    const struct hal_ops *h = &b->ops;
    h->step(h->ctx, 1u);
    h->timer_arm(h->ctx, b->now + 1920u);
}
