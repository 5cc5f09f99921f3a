/* sim: the public in-process API (fcsim/sim.h) — configuration, validation and a mutex around each board call.
 * SPDX-License-Identifier: MIT */
#include "fcsim/sim.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "board.h"

#define FAULTS_MAX     64u
#define DEFAULT_RUN_US 1000000u

struct fcsim {
    pthread_mutex_t lock;
    struct board b;
};

void fcsim_config_default(struct fcsim_config *cfg, uint32_t index)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->axes = 3;
    for (unsigned a = 0; a < FCSIM_MAX_AXES; a++) {
        struct fcsim_axis_cfg *x = &cfg->axis[a];
        x->steps_per_mm = 80.0; /* 1.8° motor, 16 microsteps, GT2 belt on a 20-tooth pulley */
        x->start_mm = 100.0;
        x->stop_min_mm = -5.0;
        x->stop_max_mm = 305.0;
        x->limit[FCSIM_END_MIN] = (struct fcsim_switch_cfg){true, FCSIM_SWITCH_NO, 0.0, 200};
        x->limit[FCSIM_END_MAX] = (struct fcsim_switch_cfg){true, FCSIM_SWITCH_NO, 300.0, 200};
    }
    cfg->clock = FCSIM_CLOCK_FAST;
    cfg->uid[0] = 0x0053494Du; /* "SIM" */
    cfg->uid[1] = 0x46430000u + index;
    cfg->uid[2] = 0x00000001u;
    cfg->seed = 1;
    cfg->loop_period_us = 20;
    cfg->inputs = (1u << FCSIM_IN_INTERLOCK_CLOSED) | (1u << FCSIM_IN_POWER_GOOD);
    cfg->step_timer_hz = 96000000u;
}

int fcsim_uid_from_serial(const char *serial, uint32_t uid[3])
{
    size_t n = serial ? strlen(serial) : 0;
    if (n == 0 || n > 24) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    uint32_t w[3] = {0, 0, 0};
    for (size_t i = 0; i < 24; i++) {
        char ch = i < 24 - n ? '0' : serial[i - (24 - n)];
        unsigned v;
        if (ch >= '0' && ch <= '9') {
            v = (unsigned)(ch - '0');
        } else if (ch >= 'a' && ch <= 'f') {
            v = (unsigned)(ch - 'a' + 10);
        } else if (ch >= 'A' && ch <= 'F') {
            v = (unsigned)(ch - 'A' + 10);
        } else {
            return FC_ERR_INVALID_ARGUMENT;
        }
        w[i / 8] = (w[i / 8] << 4) | v;
    }
    memcpy(uid, w, sizeof w);
    return FC_OK;
}

static bool finite_pos(double v)
{
    return isfinite(v) && v > 0.0;
}

static int check_config(const struct fcsim_config *c)
{
    if (c->axes < 2 || c->axes > FCSIM_MAX_AXES) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (c->clock != FCSIM_CLOCK_FAST && c->clock != FCSIM_CLOCK_REALTIME) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (c->loop_period_us < 1 || c->loop_period_us > 100000) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (c->step_timer_hz < 1000000u || c->step_timer_hz > 100000000u) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (unsigned a = 0; a < c->axes; a++) {
        const struct fcsim_axis_cfg *x = &c->axis[a];
        if (!finite_pos(x->steps_per_mm) || x->steps_per_mm > 1e6) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (!isfinite(x->stop_min_mm) || !isfinite(x->stop_max_mm) || !isfinite(x->start_mm)) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (!(x->stop_min_mm < x->stop_max_mm) || x->start_mm < x->stop_min_mm || x->start_mm > x->stop_max_mm) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (fabs(x->stop_min_mm) * x->steps_per_mm > 1e15 || fabs(x->stop_max_mm) * x->steps_per_mm > 1e15) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        for (unsigned e = 0; e < 2; e++) {
            const struct fcsim_switch_cfg *s = &x->limit[e];
            if (s->type != FCSIM_SWITCH_NO && s->type != FCSIM_SWITCH_NC) {
                return FC_ERR_INVALID_ARGUMENT;
            }
            if (!isfinite(s->position_mm) || fabs(s->position_mm) * x->steps_per_mm > 1e15) {
                return FC_ERR_INVALID_ARGUMENT;
            }
            if (s->bounce_us > 1000000u) {
                return FC_ERR_INVALID_ARGUMENT;
            }
        }
    }
    if (c->inputs >> FCSIM_IN_COUNT) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return FC_OK;
}

static void lock(struct fcsim *s)
{
    pthread_mutex_lock(&s->lock);
}
static void unlock(struct fcsim *s)
{
    pthread_mutex_unlock(&s->lock);
}

/* Apply parsed faults after checking all of them (all or nothing). */
static int inject_all(struct board *b, const struct fcsim_fault *f, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        int rc = board_check_fault(b, &f[i]);
        if (rc != FC_OK) {
            return rc;
        }
    }
    if (n > BOARD_MAX_SCHEDULED - b->n_sched) {
        return FC_ERR_NO_MEMORY;
    }
    for (size_t i = 0; i < n; i++) {
        (void)board_inject(b, &f[i]);
    }
    return FC_OK;
}

int fcsim_create(const struct fcsim_config *cfg, struct fcsim **out)
{
    return fcsim_create_on(cfg, NULL, NULL, out);
}

int fcsim_create_on(const struct fcsim_config *cfg, const struct dcd_ops *dcd, void *dcd_ctx, struct fcsim **out)
{
    if (!cfg || !out || (dcd && cfg->clock != FCSIM_CLOCK_REALTIME)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = NULL;
    int rc = check_config(cfg);
    if (rc != FC_OK) {
        return rc;
    }
    struct fcsim_fault faults[FAULTS_MAX];
    size_t nf = 0;
    if (fcsim_parse_faults(cfg->faults, faults, FAULTS_MAX, &nf, NULL, 0) != FC_OK) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    struct fcsim *s = calloc(1, sizeof *s);
    if (!s) {
        return FC_ERR_NO_MEMORY;
    }
    pthread_mutex_init(&s->lock, NULL);
    lock(s); /* an external controller's events may arrive as soon as the board connects */
    rc = board_init(&s->b, cfg, dcd, dcd_ctx);
    if (rc == FC_OK) {
        board_run_to(&s->b, s->b.clock.now_ns); /* the first boot */
        if (s->b.init_rc != FW_CORE_INIT_OK) {
            board_free(&s->b);
            rc = FC_ERR_DEVICE;
        }
    }
    if (rc == FC_OK) {
        rc = inject_all(&s->b, faults, nf);
        if (rc != FC_OK) {
            board_free(&s->b);
        }
    }
    unlock(s);
    if (rc != FC_OK) {
        pthread_mutex_destroy(&s->lock);
        free(s);
        return rc;
    }
    *out = s;
    return FC_OK;
}

void fcsim_destroy(struct fcsim *sim)
{
    if (!sim) {
        return;
    }
    board_free(&sim->b);
    pthread_mutex_destroy(&sim->lock);
    free(sim);
}

/* Real-time mode: bring the board up to the wall clock before host traffic, so it arrives at the right time. */
static void catch_up(struct board *b)
{
    if (b->clock.realtime) {
        board_run_to(b, vclock_wall_target(&b->clock));
    }
}

static void to_out_fifo(void *arg, const uint8_t *data, size_t n)
{
    struct board *b = arg;
    (void)byte_fifo_put(&b->host.out_pending, data, n);
}

int fcsim_bulk_out(struct fcsim *sim, const uint8_t *data, size_t len)
{
    if (!sim || (!data && len)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!board_inproc_usb(&sim->b)) {
        return FC_ERR_STATE;
    }
    if (len > INT32_MAX) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    catch_up(b);
    int rc = (int)len;
    size_t space = byte_fifo_space(&b->host.out_pending);
    if (!b->host.attached || b->usb.configuration == 0) {
        rc = FC_ERR_NO_DEVICE;
    } else if (sim_dcd_out_halted(&b->host)) {
        rc = FC_ERR_STALL;
    } else if (len > (space > b->link_out.n ? space - b->link_out.n : 0)) {
        rc = FC_ERR_AGAIN;
    }
    if (rc >= 0) {
        link_faults_feed(&b->link_out, &b->prng, data, len, to_out_fifo, b);
        board_deliver_out(b);
        board_kick(b);
        if (b->clock.realtime) {
            board_run_to(b, b->clock.now_ns);
        }
    }
    unlock(sim);
    return rc;
}

static int bulk_in_locked(struct board *b, uint8_t *buf, size_t cap)
{
    int rc = sim_dcd_bulk_in(&b->host, buf, cap);
    if (rc >= 0) {
        board_check_halt(b);
    }
    return rc;
}

/* The checks both bulk IN calls make; clamps *cap to what the int result can count. */
static int bulk_in_args(struct fcsim *sim, const uint8_t *buf, size_t *cap)
{
    if (!sim || (!buf && *cap)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!board_inproc_usb(&sim->b)) {
        return FC_ERR_STATE;
    }
    if (*cap > INT32_MAX) {
        *cap = INT32_MAX;
    }
    return FC_OK;
}

int fcsim_bulk_in(struct fcsim *sim, uint8_t *buf, size_t cap)
{
    int arg = bulk_in_args(sim, buf, &cap);
    if (arg != FC_OK) {
        return arg;
    }
    lock(sim);
    int rc = bulk_in_locked(&sim->b, buf, cap);
    unlock(sim);
    return rc;
}

/* Virtual ns `us` microseconds after now_ns, saturating. */
static uint64_t after_us(uint64_t now_ns, uint64_t us)
{
    return us > (UINT64_MAX - now_ns) / 1000u ? UINT64_MAX : now_ns + us * 1000u;
}

static void run_locked(struct board *b, uint64_t max_us)
{
    if (b->clock.realtime) {
        board_run_to(b, vclock_wall_target(&b->clock));
        return;
    }
    if (max_us == 0) {
        max_us = DEFAULT_RUN_US;
    }
    (void)board_run_busy(b, after_us(b->clock.now_ns, max_us), true);
}

int fcsim_bulk_in_run(struct fcsim *sim, uint8_t *buf, size_t cap)
{
    int arg = bulk_in_args(sim, buf, &cap);
    if (arg != FC_OK) {
        return arg;
    }
    lock(sim);
    int rc = bulk_in_locked(&sim->b, buf, cap);
    if (rc == FC_ERR_AGAIN) {
        run_locked(&sim->b, 0);
        rc = bulk_in_locked(&sim->b, buf, cap);
    }
    unlock(sim);
    return rc;
}

int fcsim_control(struct fcsim *sim, const struct fcsim_setup *setup, uint8_t *data)
{
    if (!sim || !setup || (!data && setup->wLength)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!board_inproc_usb(&sim->b)) {
        return FC_ERR_STATE;
    }
    lock(sim);
    struct board *b = &sim->b;
    catch_up(b);
    uint8_t config_before = b->usb.configuration;
    int rc = b->halt == HALT_NONE ? sim_dcd_control(&b->host, setup, data) : FC_ERR_NO_DEVICE;
    if (rc >= 0 && b->usb.configuration != config_before) {
        board_link_reset(b); /* SET_CONFIGURATION resets the link: framing starts over */
    }
    if (b->detach_requested) {
        b->detach_requested = false;
        board_detach_to_bootloader(b);
    }
    if (rc >= 0 && setup->bmRequestType == FCP_USB_RT_VENDOR_OUT && setup->bRequest == FCP_USB_REQ_SAFETY) {
        board_run_to(b, b->clock.now_ns); /* the safety channel's STOP/ESTOP is carried out at once */
    }
    unlock(sim);
    return rc;
}

int fcsim_usb_event(struct fcsim *sim, void (*fn)(struct usbd *usb, void *arg), void *arg)
{
    if (!sim || !fn) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    catch_up(b);
    int rc = FC_ERR_NO_DEVICE;
    if (b->halt == HALT_NONE && b->usb_attached) {
        uint8_t config_before = b->usb.configuration;
        fn(&b->usb, arg);
        if (b->usb.configuration != config_before) {
            board_link_reset(b);
        }
        if (b->detach_requested) {
            b->detach_requested = false;
            board_detach_to_bootloader(b);
        }
        board_kick(b);
        board_run_to(b, b->clock.now_ns);
        rc = FC_OK;
    }
    unlock(sim);
    return rc;
}

int fcsim_descriptors(struct fcsim *sim, uint8_t *buf, size_t cap)
{
    if (!sim || (!buf && cap)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    size_t total = FCP_USB_DEVICE_DESC_LEN + FCP_USB_CONFIG_DESC_LEN;
    uint8_t all[FCP_USB_DEVICE_DESC_LEN + FCP_USB_CONFIG_DESC_LEN];
    memcpy(all, fcp_usb_device_desc, FCP_USB_DEVICE_DESC_LEN);
    memcpy(all + FCP_USB_DEVICE_DESC_LEN, fcp_usb_config_desc, FCP_USB_CONFIG_DESC_LEN);
    memcpy(buf, all, cap < total ? cap : total);
    return (int)total;
}

int fcsim_serial(struct fcsim *sim, char *buf, size_t cap)
{
    if (!sim || !buf) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    size_t n = strlen(sim->b.serial); /* fixed at creation: no lock needed */
    if (cap <= n) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memcpy(buf, sim->b.serial, n + 1);
    return (int)n;
}

int fcsim_info(struct fcsim *sim, struct fcsim_info *info)
{
    if (!sim || !info) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    catch_up(b);
    *info = (struct fcsim_info){
        .now_us = b->clock.now_ns / 1000u,
        .attached = b->usb_attached,
        .powered = true,
        .bootloader = b->halt == HALT_BOOTLOADER && !b->halt_action,
        .configuration = b->usb.configuration,
        .boots = b->boots,
        .usb_generation = b->usb_generation,
        .axes = b->cfg.axes,
        .dropped_out = b->link_out.dropped,
        .dropped_in = b->link_in.dropped,
        .corrupted_out = b->link_out.corrupted,
        .corrupted_in = b->link_in.corrupted,
    };
    unlock(sim);
    return FC_OK;
}

int fcsim_run(struct fcsim *sim, uint64_t max_us)
{
    if (!sim) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    run_locked(&sim->b, max_us);
    unlock(sim);
    return FC_OK;
}

int fcsim_advance(struct fcsim *sim, uint64_t us)
{
    if (!sim) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    int rc = FC_OK;
    if (b->clock.realtime) {
        rc = FC_ERR_STATE;
    } else if (us > (UINT64_MAX - b->clock.now_ns) / 1000u) {
        rc = FC_ERR_INVALID_ARGUMENT;
    } else {
        board_run_to(b, b->clock.now_ns + us * 1000u);
    }
    unlock(sim);
    return rc;
}

int fcsim_run_until_idle(struct fcsim *sim, uint64_t max_us, uint64_t *ran_us)
{
    if (!sim) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    int rc;
    if (b->clock.realtime) {
        rc = FC_ERR_STATE;
    } else {
        uint64_t start = b->clock.now_ns;
        rc = board_run_busy(b, after_us(start, max_us), false) ? FC_OK : FC_ERR_AGAIN;
        if (ran_us) {
            *ran_us = (b->clock.now_ns - start) / 1000u;
        }
    }
    unlock(sim);
    return rc;
}

uint64_t fcsim_now_us(struct fcsim *sim)
{
    if (!sim) {
        return 0;
    }
    lock(sim);
    catch_up(&sim->b);
    uint64_t t = sim->b.clock.now_ns / 1000u;
    unlock(sim);
    return t;
}

int fcsim_monotonic_ns(struct fcsim *sim, uint64_t virtual_us, uint64_t *monotonic_ns)
{
    if (!sim || !monotonic_ns) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    const struct vclock *c = &sim->b.clock;
    const int rc = c->realtime ? FC_OK : FC_ERR_STATE;
    if (c->realtime) {
        *monotonic_ns = c->wall_epoch_ns + virtual_us * 1000u;
    }
    unlock(sim);
    return rc;
}

int fcsim_next_deadline(struct fcsim *sim, uint64_t *monotonic_ns)
{
    if (!sim || !monotonic_ns) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    enum vclock_timer t;
    uint64_t at;
    int rc = FC_ERR_AGAIN;
    if (b->clock.realtime && vclock_next(&b->clock, &t, &at)) {
        *monotonic_ns = b->clock.wall_epoch_ns + at;
        rc = FC_OK;
    } else if (!b->clock.realtime) {
        rc = FC_ERR_STATE;
    }
    unlock(sim);
    return rc;
}

int fcsim_axis(struct fcsim *sim, unsigned axis, struct fcsim_axis_state *out)
{
    if (!sim || !out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    int rc = FC_ERR_RANGE;
    if (axis < b->cfg.axes) {
        catch_up(b);
        const struct motor *m = &b->axis[axis];
        *out = (struct fcsim_axis_state){.steps = m->steps,
                                         .mm = motor_mm(m),
                                         .dir = m->dir,
                                         .enabled = m->enabled,
                                         .pulses = m->pulses,
                                         .missed = m->missed,
                                         .stalled = m->stalled};
        for (unsigned e = 0; e < 2; e++) {
            out->pressed[e] = b->sw[axis][e].pressed;
            out->level[e] = limit_switch_level(&b->sw[axis][e], b->clock.now_ns);
        }
        rc = FC_OK;
    }
    unlock(sim);
    return rc;
}

uint64_t fcsim_trigger_count(struct fcsim *sim)
{
    if (!sim) {
        return 0;
    }
    lock(sim);
    catch_up(&sim->b);
    uint64_t n = sim->b.triggers.count;
    unlock(sim);
    return n;
}

int fcsim_trigger_log(struct fcsim *sim, uint64_t first, struct fcsim_trigger_pulse *out, size_t cap)
{
    if (!sim || (!out && cap)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (cap > INT32_MAX) {
        cap = INT32_MAX;
    }
    lock(sim);
    catch_up(&sim->b);
    int rc = trigger_log_copy(&sim->b.triggers, first, out, cap);
    unlock(sim);
    return rc;
}

int fcsim_io(struct fcsim *sim, struct fcsim_io_state *out)
{
    if (!sim || !out) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    struct board *b = &sim->b;
    catch_up(b);
    *out = (struct fcsim_io_state){.trigger = b->trigger_pin,
                                   .aux_on = b->aux_on,
                                   .enabled = b->enabled,
                                   .aux_changes = b->aux_changes,
                                   .inputs = b->inputs,
                                   .pins = board_pins(b)};
    unlock(sim);
    return FC_OK;
}

int fcsim_set_input(struct fcsim *sim, unsigned input, bool value)
{
    if (!sim) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (input >= FCSIM_IN_COUNT) {
        return FC_ERR_RANGE;
    }
    lock(sim);
    struct board *b = &sim->b;
    catch_up(b);
    uint32_t next = value ? b->inputs | (1u << input) : b->inputs & ~(1u << input);
    if (next != b->inputs) {
        b->inputs = next;
        board_input_changed(b);
    }
    unlock(sim);
    return FC_OK;
}

int fcsim_inject(struct fcsim *sim, const struct fcsim_fault *fault)
{
    if (!sim || !fault) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    lock(sim);
    catch_up(&sim->b);
    int rc = board_check_fault(&sim->b, fault);
    if (rc == FC_OK) {
        rc = board_inject(&sim->b, fault);
    }
    unlock(sim);
    return rc;
}

int fcsim_inject_spec(struct fcsim *sim, const char *spec, char *err, size_t errlen)
{
    if (!sim || !spec) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    struct fcsim_fault faults[FAULTS_MAX];
    size_t n = 0;
    int rc = fcsim_parse_faults(spec, faults, FAULTS_MAX, &n, err, errlen);
    if (rc != FC_OK) {
        return rc;
    }
    lock(sim);
    catch_up(&sim->b);
    rc = inject_all(&sim->b, faults, n);
    unlock(sim);
    if (rc != FC_OK && err && errlen) {
        const char *why = rc == FC_ERR_RANGE ? "axis out of range for this controller" : fc_result_message(rc);
        snprintf(err, errlen, "fault plan '%s': %s", spec, why);
    }
    return rc == FC_ERR_RANGE ? FC_ERR_INVALID_ARGUMENT : rc;
}
