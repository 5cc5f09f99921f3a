/* motion.c — MOVE/TRIGGER execution: checks, bounded queue, backlash overshoot + approach, settle, trigger, STOP.
 * SPDX-License-Identifier: MIT
 * Calls down only (stepper, profile, inputs, events): the end of the moves and an internal planning failure are
 * returned to the machine as a struct fw_report; the device state is read (c->sm.state), written only there. */
#include "fwcore/motion.h"

#include <string.h>

#include "fwcore/config_fields.h"
#include "fwcore/core.h"
#include "fwcore/events.h"
#include "fwcore/wide.h"

void motion_init(struct fw_core *c)
{
    memset(&c->mo, 0, sizeof c->mo);
}

uint16_t motion_current_id(const struct fw_core *c)
{
    const struct motion *mo = &c->mo;
    return (mo->stage == MOTION_OVERSHOOT || mo->stage == MOTION_FINAL) ? mo->cur.move_id : FCP_MOVE_ID_NONE;
}

uint8_t motion_queue_depth(const struct fw_core *c)
{
    return c->mo.q_count;
}

uint8_t motion_queue_free(const struct fw_core *c)
{
    return (uint8_t)(MOTION_QUEUE - c->mo.q_count);
}

int32_t motion_position_um(const struct fw_core *c, unsigned a)
{
    if (a >= HAL_MAX_AXES || !(c->cfg.configured & (1u << a))) {
        return 0;
    }
    return config_steps_to_um(&c->cfg, a, c->st.pos[a]);
}

/* The smaller of an axis limit and a per-move cap (0 = no cap). */
static uint32_t capped(uint32_t limit, uint32_t cap)
{
    return (cap != 0 && cap < limit) ? cap : limit;
}

void motion_job_defaults(struct fw_core *c)
{
    struct stepper_job *job = &c->st.job;
    memset(job, 0, sizeof *job);
    job->halt_mask = inputs_halt_mask(c);
    job->overrun_ticks = 0x7FFFFFFFu;
    job->trig_level = c->cfg.dev[FW_DK_TRIGGER_ACTIVE_LOW] == 0;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (c->cfg.axis[a].flags & FCP_AXIS_FLAG_INVERT_DIR) {
            job->invert_mask |= (uint8_t)(1u << a);
        }
    }
}

/* Add axis a to the job with D steps toward `to`, cruise period (32.32) and K. */
static bool add_axis(struct fw_core *c, unsigned a, int32_t to, uint64_t period, uint64_t k)
{
    struct stepper_job *job = &c->st.job;
    int64_t d = (int64_t)to - c->st.pos[a];
    if (profile_plan(&job->prof[a], (uint32_t)(d > 0 ? d : -d), period, k) != PROFILE_OK) {
        return false;
    }
    job->axis_mask |= (uint8_t)(1u << a);
    job->dir[a] = d > 0 ? 1 : -1;
    if (job->prof[a].period_min < job->overrun_ticks) {
        job->overrun_ticks = job->prof[a].period_min;
    }
    return true;
}

bool motion_plan_axis(struct fw_core *c, unsigned a, int32_t to, uint32_t v_um_s, uint32_t acc_um_s2)
{
    uint32_t period;
    uint64_t k;
    if (to == c->st.pos[a]) {
        return true;
    }
    return config_profile_params(&c->cfg, c->hal, a, v_um_s, acc_um_s2, &period, &k) == PROFILE_OK &&
           add_axis(c, a, to, (uint64_t)period << 32, k);
}

bool motion_plan_line(struct fw_core *c, uint8_t mask, const int32_t to[HAL_MAX_AXES],
                      const uint32_t v_um_s[HAL_MAX_AXES], const uint32_t acc_um_s2[HAL_MAX_AXES])
{
    /* Axis i gets v_i = D_i / T and a_i = D_i / T^2 of one normalised profile: P_i = PI / D_i with
     * PI = max_i(Q_i D_i) (Q_i = the axis's integer minimum period; PI also >= f sum(D) / FW_MAX_AGGREGATE_RATE), K_i = ceil(KAPPA_j D_j / D_i) with j the axis
     * maximising kappa_i D_i. So every axis stays within its limits (floor(P_i) >= Q_i, K_i >= kappa_i) and all
     * share T_a and the end time: a straight line, to within a step. An axis so short that its period would
     * exceed the generator's range is clamped (it then runs ahead of the line, still inside its limits). */
    uint32_t d[HAL_MAX_AXES] = {0}, q[HAL_MAX_AXES] = {0};
    uint64_t kappa[HAL_MAX_AXES] = {0}, pi = 0, sum_d = 0;
    int j = -1;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (!(mask & (1u << a)) || to[a] == c->st.pos[a]) {
            continue;
        }
        int64_t dd = (int64_t)to[a] - c->st.pos[a];
        d[a] = (uint32_t)(dd > 0 ? dd : -dd);
        if (config_profile_params(&c->cfg, c->hal, a, v_um_s[a], acc_um_s2[a], &q[a], &kappa[a]) != PROFILE_OK) {
            return false;
        }
        uint64_t qd = (uint64_t)q[a] * d[a];
        pi = qd > pi ? qd : pi;
        sum_d += d[a];
        if (j < 0 || wide_cmp(wide_mul(kappa[a], d[a]), wide_mul(kappa[j], d[j])) > 0) {
            j = (int)a;
        }
    }
    /* The axes together step at f * sum(D) / PI per second: keep that below FW_MAX_AGGREGATE_RATE. */
    uint64_t pi_agg = ((uint64_t)c->hal->step_timer_hz * sum_d + FW_MAX_AGGREGATE_RATE - 1u) / FW_MAX_AGGREGATE_RATE;
    pi = pi_agg > pi ? pi_agg : pi;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (d[a] == 0) {
            continue;
        }
        bool ok;
        uint64_t period = wide_muldiv(pi, PROFILE_ONE, d[a], false, &ok);
        if (!ok || period > PROFILE_PLAN_MAX_P) {
            period = PROFILE_PLAN_MAX_P;
        }
        uint64_t k = wide_muldiv(kappa[j], d[j], d[a], true, &ok);
        if (!ok || k > PROFILE_PLAN_MAX_K) {
            k = PROFILE_PLAN_MAX_K;
        }
        if (!add_axis(c, a, to[a], period, k)) {
            return false;
        }
    }
    return true;
}

/* Where axis a goes first so that it reaches its target in its approach direction (clamped to travel). */
static int32_t overshoot_point(const struct fw_core *c, unsigned a, int32_t target)
{
    const fcp_configure_axis_msg_t *ax = &c->cfg.axis[a];
    bool approach_up = !(ax->flags & FCP_AXIS_FLAG_APPROACH_FROM_MAX);
    int32_t bl = config_um_to_steps(&c->cfg, a, (int32_t)ax->backlash_um);
    int32_t lo = config_um_to_steps(&c->cfg, a, ax->travel_min_um),
            hi = config_um_to_steps(&c->cfg, a, ax->travel_max_um);
    int64_t p = approach_up ? (int64_t)target - bl : (int64_t)target + bl;
    return (int32_t)(p < lo ? lo : (p > hi ? hi : p));
}

static struct fw_report finish_move(struct fw_core *c, uint8_t result);

/* Plan and start the current stage of the running move. */
static struct fw_report begin_segment(struct fw_core *c)
{
    struct motion *mo = &c->mo;
    struct stepper_job *job = &c->st.job;
    int32_t to[HAL_MAX_AXES] = {0};
    uint32_t v[HAL_MAX_AXES] = {0}, acc[HAL_MAX_AXES] = {0}, settle_us = 0;
    motion_job_defaults(c);
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (!(mo->cur.axis_mask & (1u << a))) {
            continue;
        }
        const fcp_configure_axis_msg_t *ax = &c->cfg.axis[a];
        bool over = mo->stage == MOTION_OVERSHOOT && (mo->approach_mask & (1u << a));
        to[a] = over ? overshoot_point(c, a, mo->target[a]) : mo->target[a];
        v[a] = capped(ax->max_velocity_um_s, mo->cur.max_velocity_um_s);
        acc[a] = capped(ax->max_accel_um_s2, mo->cur.max_accel_um_s2);
        if (ax->settle_us > settle_us) {
            settle_us = ax->settle_us;
        }
    }
    if (!motion_plan_line(c, mo->cur.axis_mask, to, v, acc)) {
        return fw_report_fault(FCP_FAULT_INTERNAL, FCP_NONE_U8, 0, true); /* checked at submit: cannot happen */
    }
    if (mo->stage == MOTION_FINAL) {
        job->settle_ticks = stepper_us_to_ticks(c, settle_us);
        if (mo->cur.flags & FCP_MOVE_FLAG_TRIGGER) {
            job->trig_count = mo->cur.trigger_count;
            job->trig_width_ticks = (uint32_t)stepper_us_to_ticks(c, mo->cur.trigger_width_us);
            job->trig_interval_ticks = stepper_us_to_ticks(c, mo->cur.trigger_interval_us);
        }
    }
    mo->trig_count = job->trig_count;
    if (job->axis_mask == 0 && job->settle_ticks == 0 && job->trig_count == 0) {
        return motion_on_done(c, 0); /* nothing to wait for */
    }
    stepper_start(c);
    return fw_report_none();
}

static struct fw_report start_move(struct fw_core *c, const fcp_move_msg_t *m)
{
    struct motion *mo = &c->mo;
    mo->cur = *m;
    mo->stopping = false;
    mo->approach_mask = 0;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (!(m->axis_mask & (1u << a))) {
            continue;
        }
        int32_t tgt = config_um_to_steps(&c->cfg, a, m->target_um[a]);
        int32_t pos = c->st.pos[a];
        mo->target[a] = tgt;
        bool approach_up = !(c->cfg.axis[a].flags & FCP_AXIS_FLAG_APPROACH_FROM_MAX);
        if (c->cfg.axis[a].backlash_um != 0 && tgt != pos && (tgt > pos) != approach_up &&
            overshoot_point(c, a, tgt) != tgt) {
            mo->approach_mask |= (uint8_t)(1u << a);
        }
    }
    mo->stage = mo->approach_mask ? MOTION_OVERSHOOT : MOTION_FINAL;
    return begin_segment(c);
}

struct fw_report motion_start(struct fw_core *c, const fcp_move_msg_t *m)
{
    return start_move(c, m);
}

fcp_err_t motion_submit(struct fw_core *c, const fcp_move_msg_t *m, fcp_move_queued_msg_t *rsp, fcp_diag_t *diag,
                        bool *start)
{
    *start = false;
    struct motion *mo = &c->mo;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (!(m->axis_mask & (1u << a))) {
            continue;
        }
        diag->field = MV_AXIS_MASK;
        diag->detail = (int32_t)a;
        if (a >= c->hal->axis_count || !(c->cfg.configured & (1u << a))) {
            return FCP_ERR_AXIS_UNCONFIGURED;
        }
        const fcp_configure_axis_msg_t *ax = &c->cfg.axis[a];
        diag->field = MV_TARGET;
        if (m->target_um[a] < ax->travel_min_um || m->target_um[a] > ax->travel_max_um) {
            diag->detail = m->target_um[a] < ax->travel_min_um ? ax->travel_min_um : ax->travel_max_um;
            return FCP_ERR_OUT_OF_TRAVEL;
        }
        uint32_t period;
        uint64_t k;
        int r = config_profile_params(&c->cfg, c->hal, a, capped(ax->max_velocity_um_s, m->max_velocity_um_s),
                                      capped(ax->max_accel_um_s2, m->max_accel_um_s2), &period, &k);
        if (r != PROFILE_OK) {
            diag->field = r == PROFILE_ESLOW ? MV_MAX_VELOCITY : MV_MAX_ACCEL;
            diag->detail = 0;
            return FCP_ERR_BAD_VALUE;
        }
    }
    diag->field = FCP_NONE_U8;
    diag->detail = 0;
    if ((m->flags & FCP_MOVE_FLAG_TRIGGER) && !(c->hal->outputs_present & (1u << HAL_OUT_TRIGGER))) {
        diag->field = MV_FLAGS;
        diag->detail = FCP_CAP_CAMERA_TRIGGER;
        return FCP_ERR_NOT_SUPPORTED;
    }
    if (mo->stage == MOTION_TRIGGER) {
        return FCP_ERR_BUSY;
    }
    if (mo->stage != MOTION_NONE) {
        if (mo->q_count >= MOTION_QUEUE) {
            return FCP_ERR_QUEUE_FULL;
        }
        mo->queue[(mo->q_head + mo->q_count) % MOTION_QUEUE] = *m;
        mo->q_count++;
    } else {
        *start = true; /* the machine enters MOVING, then calls motion_start */
    }
    rsp->move_id = m->move_id;
    rsp->queue_depth = mo->q_count;
    rsp->queue_free = (uint8_t)(MOTION_QUEUE - mo->q_count);
    return FCP_ERR_OK;
}

fcp_err_t motion_trigger(struct fw_core *c, const fcp_trigger_msg_t *t)
{
    struct motion *mo = &c->mo;
    if (!(c->hal->outputs_present & (1u << HAL_OUT_TRIGGER))) {
        return FCP_ERR_NOT_SUPPORTED;
    }
    if (mo->stage != MOTION_NONE || stepper_busy(&c->st)) {
        return FCP_ERR_BUSY;
    }
    motion_job_defaults(c);
    c->st.job.trig_count = t->count;
    c->st.job.trig_width_ticks = (uint32_t)stepper_us_to_ticks(c, t->width_us);
    c->st.job.trig_interval_ticks = stepper_us_to_ticks(c, t->interval_us);
    mo->stage = MOTION_TRIGGER;
    mo->trig_count = t->count;
    stepper_start(c);
    return FCP_ERR_OK;
}

/* Empty the queue (STOP, fault, e-stop): PROTOCOL.md sends MOVE_DONE only for the running move. */
static void flush_queue(struct fw_core *c)
{
    c->mo.q_head = 0;
    c->mo.q_count = 0;
}

/* The running move is over: report it, then start the next queued one or hand SETTLE to the machine. */
static struct fw_report finish_move(struct fw_core *c, uint8_t result)
{
    struct motion *mo = &c->mo;
    mo->stage = MOTION_NONE;
    if (result != FCP_MOVE_REACHED) {
        flush_queue(c);
    }
    int32_t position_um[HAL_MAX_AXES];
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        position_um[a] = motion_position_um(c, a);
    }
    ev_move_done(c, mo->cur.move_id, result, motion_queue_depth(c), position_um);
    mo->stopping = false;
    if (c->sm.state != FCP_STATE_MOVING) {
        return fw_report_none(); /* a fault or e-stop took over */
    }
    if (mo->q_count != 0) {
        fcp_move_msg_t next = mo->queue[mo->q_head];
        mo->q_head = (uint8_t)((mo->q_head + 1u) % MOTION_QUEUE);
        mo->q_count--;
        if (mo->q_count == (uint8_t)c->cfg.dev[FW_DK_QUEUE_LOW_MARK]) {
            ev_queue_low(c, motion_queue_depth(c), motion_queue_free(c));
        }
        return start_move(c, &next);
    }
    return fw_report_settle();
}

struct fw_report motion_on_done(struct fw_core *c, uint16_t flags)
{
    struct motion *mo = &c->mo;
    bool cut = mo->stopping || (flags & STEPPER_DONE_STOPPED);
    switch (mo->stage) {
    case MOTION_TRIGGER:
        mo->stage = MOTION_NONE;
        break;
    case MOTION_OVERSHOOT:
        if (cut) {
            return finish_move(c, c->sm.state == FCP_STATE_MOVING ? FCP_MOVE_STOPPED : FCP_MOVE_ABORTED);
        }
        mo->stage = MOTION_FINAL;
        return begin_segment(c);
    case MOTION_FINAL:
        return finish_move(c, !cut ? FCP_MOVE_REACHED
                                   : (c->sm.state == FCP_STATE_MOVING ? FCP_MOVE_STOPPED : FCP_MOVE_ABORTED));
    default:
        break; /* a job of the homing sequence, or a notice from a job already aborted */
    }
    return fw_report_none();
}

void motion_stop(struct fw_core *c)
{
    struct motion *mo = &c->mo;
    flush_queue(c);
    if (mo->stage == MOTION_NONE) {
        return;
    }
    mo->stopping = true;
    stepper_stop_request(&c->st);
}

void motion_abort(struct fw_core *c)
{
    struct motion *mo = &c->mo;
    flush_queue(c);
    if (mo->stage == MOTION_NONE) {
        return;
    }
    if (stepper_busy(&c->st)) {
        /* Decelerating (host watchdog, interlock): MOVE_DONE ABORTED when the axes are at rest. */
        mo->stopping = true;
        stepper_stop_request(&c->st);
        return;
    }
    if (mo->stage == MOTION_TRIGGER) {
        mo->stage = MOTION_NONE;
        return;
    }
    (void)finish_move(c, FCP_MOVE_ABORTED); /* the state is FAULT or ESTOP already: nothing to report */
}
