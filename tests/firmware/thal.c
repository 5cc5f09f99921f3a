/* thal.c — the test HAL: virtual time, step ISR scheduling, axis/switch/flash/link models (see thal.h).
 * SPDX-License-Identifier: MIT */
#include "thal.h"

#include <assert.h>
#include <string.h>

static struct thal *T(void *ctx)
{
    return ctx;
}

static uint32_t rnd(struct thal *t)
{
    t->rng = t->rng * 1664525u + 1013904223u;
    return t->rng >> 8;
}

/* Physical switch state from the position, then the electrical level (with bounce, stuck, missing). */
static void switch_update(struct thal *t, unsigned a)
{
    for (unsigned s = 0; s < 2; s++) {
        struct thal_switch *w = &t->sw[a][s];
        bool p = s == 0 ? t->pos[a] <= w->at : t->pos[a] >= w->at;
        if (p != w->pressed) {
            w->pressed = p;
            w->chatter_until = t->now + w->bounce_ticks;
        }
    }
}

static bool switch_level(struct thal *t, struct thal_switch *w)
{
    bool pressed = w->stuck ? true : (w->missing ? false : w->pressed);
    if (!w->stuck && !w->missing && t->now < w->chatter_until) {
        pressed = (rnd(t) & 1u) != 0;
    }
    return pressed ? !w->active_low : w->active_low;
}

static void h_step(void *ctx, uint32_t mask)
{
    struct thal *t = T(ctx);
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (!(mask & (1u << a))) {
            continue;
        }
        int8_t d = t->dir[a] ? 1 : -1;
        t->pos[a] += d;
        t->steps_total++;
        if (t->log != NULL && t->log_len < t->log_cap) {
            t->log[t->log_len++] = (struct thal_step){t->now, (uint8_t)a, d};
        }
        switch_update(t, a);
    }
}

static void h_set_dir(void *ctx, uint8_t axis, bool positive)
{
    T(ctx)->dir[axis] = positive;
}

static uint32_t h_read_inputs(void *ctx)
{
    struct thal *t = T(ctx);
    uint32_t v = t->pins & ~HAL_IN_LIMITS_ALL;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        for (unsigned s = 0; s < 2; s++) {
            /* An absent switch reads low; the core ignores it (inputs_present). */
            if (t->sw[a][s].present && switch_level(t, &t->sw[a][s])) {
                v |= s == 0 ? HAL_IN_LIMIT_MIN(a) : HAL_IN_LIMIT_MAX(a);
            }
        }
    }
    return v;
}

static void h_set_output(void *ctx, uint8_t out, bool on)
{
    struct thal *t = T(ctx);
    assert(out < HAL_OUT_COUNT);
    if (t->out[out] != on && t->edges_len < sizeof t->edges / sizeof t->edges[0]) {
        t->edges[t->edges_len++] = (struct thal_edge){t->now, out, on};
    }
    t->out[out] = on;
}

static uint32_t h_timer_now(void *ctx)
{
    return (uint32_t)T(ctx)->now;
}

static void h_timer_arm(void *ctx, uint32_t at)
{
    struct thal *t = T(ctx);
    int32_t d = (int32_t)(at - (uint32_t)t->now);
    if (d > 0 && (uint32_t)d > t->max_arm_ahead) {
        t->max_arm_ahead = (uint32_t)d;
    }
    t->armed = true;
    t->armed_at = d > 0 ? t->now + (uint64_t)d : t->now;
}

static void h_timer_stop(void *ctx)
{
    struct thal *t = T(ctx);
    t->armed = false;
    if (t->stops++ == 0) {
        t->stop_tick = t->now;
    }
}

static uint64_t h_clock_us(void *ctx)
{
    struct thal *t = T(ctx);
    return t->now * 1000000u / t->hz;
}

static size_t h_link_tx(void *ctx, const uint8_t *data, size_t n)
{
    struct thal *t = T(ctx);
    size_t room = THAL_HOST_BUF - t->host_len;
    size_t take = n < room ? n : room;
    if (t->tx_limit != 0 && take > t->tx_limit) {
        take = t->tx_limit;
    }
    memcpy(t->host + t->host_len, data, take);
    t->host_len += take;
    return take;
}

static int h_flash_erase(void *ctx, uint8_t slot)
{
    struct thal *t = T(ctx);
    if (t->power_off || slot >= HAL_CONFIG_SLOTS) {
        return HAL_FLASH_EIO;
    }
    t->erases++;
    if (t->cut_erase >= 0) {
        long n = t->cut_erase < (long)THAL_SLOT_SIZE ? t->cut_erase : (long)THAL_SLOT_SIZE;
        memset(t->flash[slot], 0xFF, (size_t)n);
        if (n < (long)THAL_SLOT_SIZE) {
            t->flash[slot][n] |= (uint8_t)rnd(t); /* half-erased byte */
        }
        t->power_off = true;
        return HAL_FLASH_EIO;
    }
    memset(t->flash[slot], 0xFF, THAL_SLOT_SIZE);
    return HAL_FLASH_OK;
}

static int h_flash_program(void *ctx, uint8_t slot, uint32_t off, const void *data, uint32_t len)
{
    struct thal *t = T(ctx);
    const uint8_t *d = data;
    if (t->power_off || slot >= HAL_CONFIG_SLOTS || off % t->ops.flash_align || len % t->ops.flash_align ||
        off + len > THAL_SLOT_SIZE) {
        return t->power_off ? HAL_FLASH_EIO : HAL_FLASH_EARG;
    }
    t->programs++;
    for (uint32_t i = 0; i < len; i++) {
        if (t->cut_after_bytes == 0) {
            t->flash[slot][off + i] &= (uint8_t)(d[i] | rnd(t)); /* torn byte: some bits cleared */
            t->power_off = true;
            return HAL_FLASH_EIO;
        }
        if (t->cut_after_bytes > 0) {
            t->cut_after_bytes--;
        }
        t->flash[slot][off + i] &= d[i]; /* NOR: programming only clears bits */
        if (t->flash[slot][off + i] != d[i]) {
            return HAL_FLASH_EIO;
        }
    }
    return HAL_FLASH_OK;
}

static int h_flash_read(void *ctx, uint8_t slot, uint32_t off, void *buf, uint32_t len)
{
    struct thal *t = T(ctx);
    if (slot >= HAL_CONFIG_SLOTS || off + len > THAL_SLOT_SIZE) {
        return HAL_FLASH_EARG;
    }
    memcpy(buf, t->flash[slot] + off, len);
    return HAL_FLASH_OK;
}

static uint32_t h_irq_save(void *ctx)
{
    return (uint32_t)T(ctx)->irq_depth++;
}

static void h_irq_restore(void *ctx, uint32_t state)
{
    struct thal *t = T(ctx);
    t->irq_depth = (int)state;
}

static void h_kick(void *ctx)
{
    T(ctx)->kicks++;
}

static void h_reset(void *ctx)
{
    T(ctx)->resets++;
}

static void h_bootloader(void *ctx)
{
    T(ctx)->bootloaders++;
}

void thal_init(struct thal *t, unsigned axes, uint32_t hz, struct thal_step *log, size_t log_cap)
{
    memset(t, 0, sizeof *t);
    t->hz = hz;
    t->log = log;
    t->log_cap = log_cap;
    t->poll_ticks = hz / 50000u; /* 20 us main loop */
    t->cut_after_bytes = -1;
    t->cut_erase = -1;
    t->rng = 12345u;
    /* Inactive levels (hal.h): e-stop released HIGH, interlock closed LOW, aux inputs inactive HIGH,
       driver ok HIGH, power good HIGH. */
    t->pins = HAL_IN_ESTOP | HAL_IN_AUX(0) | HAL_IN_AUX(1) | HAL_IN_DRIVER_FAULT | HAL_IN_POWER_GOOD;
    memset(t->flash, 0xFF, sizeof t->flash);
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        for (unsigned s = 0; s < 2; s++) {
            t->sw[a][s].at = s == 0 ? INT64_MIN : INT64_MAX;
        }
    }
    struct hal_ops *o = &t->ops;
    o->version = HAL_VERSION;
    o->size = sizeof *o;
    o->ctx = t;
    o->axis_count = (uint8_t)axes;
    o->board_id = FCP_BOARD_UNKNOWN;
    o->build_id = 0x7e57b11du;
    o->board_uid[0] = 1;
    o->board_uid[1] = 2;
    o->board_uid[2] = 3;
    o->flags = HAL_FLAG_DFU | HAL_FLAG_PERSISTENT;
    o->inputs_present =
        HAL_IN_ESTOP | HAL_IN_INTERLOCK | HAL_IN_AUX(0) | HAL_IN_AUX(1) | HAL_IN_DRIVER_FAULT | HAL_IN_POWER_GOOD;
    o->outputs_present = (1u << HAL_OUT_TRIGGER);
    for (unsigned n = 0; n < HAL_MAX_AUX_OUT; n++) {
        o->outputs_present |= 1u << (HAL_OUT_AUX0 + n);
    }
    for (unsigned a = 0; a < axes; a++) {
        o->outputs_present |= 1u << (HAL_OUT_ENABLE0 + a);
    }
    o->step_timer_hz = hz;
    o->config_slot_size = THAL_SLOT_SIZE;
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
    o->watchdog_kick = h_kick;
    o->reset = h_reset;
    o->enter_bootloader = h_bootloader;
}

int thal_boot(struct thal *t, struct fw_core *core)
{
    t->core = core;
    t->armed = false;
    t->next_poll = t->now;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        switch_update(t, a);
    }
    return fw_core_init(core, &t->ops);
}

void thal_switch(struct thal *t, unsigned axis, unsigned side, int64_t at, bool active_low, uint64_t bounce)
{
    struct thal_switch *w = &t->sw[axis][side];
    w->present = true;
    w->at = at;
    w->active_low = active_low;
    w->bounce_ticks = bounce;
    t->ops.inputs_present |= side == 0 ? HAL_IN_LIMIT_MIN(axis) : HAL_IN_LIMIT_MAX(axis);
    w->pressed = side == 0 ? t->pos[axis] <= at : t->pos[axis] >= at; /* installed at rest: no chatter */
    w->chatter_until = 0;
}

void thal_set_pos(struct thal *t, unsigned axis, int64_t pos)
{
    t->pos[axis] = pos;
    switch_update(t, axis);
}

void thal_pins(struct thal *t, uint32_t set, uint32_t clear)
{
    t->pins = (t->pins | set) & ~clear;
}

void thal_send(struct thal *t, const uint8_t *data, size_t n)
{
    size_t done = 0;
    while (done < n) {
        size_t k = fw_core_link_rx(t->core, data + done, n - done);
        done += k;
        if (done < n) {
            fw_core_poll(t->core); /* like a port retrying after NAK */
        }
    }
}

uint64_t thal_us(const struct thal *t, uint64_t us)
{
    return us * t->hz / 1000000u;
}

void thal_run(struct thal *t, uint64_t ticks)
{
    uint64_t end = t->now + ticks;
    for (;;) {
        uint64_t next = t->next_poll;
        bool isr = t->armed && t->armed_at <= next;
        if (isr) {
            next = t->armed_at;
        }
        if (next > end) {
            t->now = end;
            return;
        }
        t->now = next;
        if (isr) {
            assert(t->irq_depth == 0);
            t->armed = false;
            uint64_t at = t->now;
            t->now += t->isr_latency;
            fw_core_step_isr(t->core);
            if (t->isr_latency != 0 && t->armed && t->armed_at < t->now) {
                t->armed_at = t->now;
            }
            t->now = at;
        } else {
            fw_core_poll(t->core);
            t->next_poll = t->now + t->poll_ticks;
        }
    }
}

bool thal_run_idle(struct thal *t, uint64_t max_ticks)
{
    uint64_t end = t->now + max_ticks;
    while (t->now < end) {
        thal_run(t, t->poll_ticks);
        if (fw_core_idle(t->core, NULL) && !t->armed) {
            return true;
        }
    }
    return false;
}
