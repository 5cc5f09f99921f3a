/* board_faults: check, schedule and apply injected faults (struct fcsim_fault) on a simulated board.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "board.h"

static bool prob_ok(double p)
{
    return p >= 0.0 && p <= 1.0;
}

int board_check_fault(const struct board *b, const struct fcsim_fault *f)
{
    if (f->at_us != FCSIM_NOW && f->at_us > UINT64_MAX / 1000u) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    switch (f->kind) {
    case FCSIM_FAULT_LINK_DROP:
    case FCSIM_FAULT_LINK_CORRUPT:
        if (f->dir < FCSIM_DIR_OUT || f->dir > FCSIM_DIR_BOTH) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        return prob_ok(f->probability) ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FCSIM_FAULT_MISSED_STEPS:
        if (f->axis >= b->cfg.axes) {
            return FC_ERR_RANGE;
        }
        return prob_ok(f->probability) ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FCSIM_FAULT_SWITCH:
        if (f->axis >= b->cfg.axes) {
            return FC_ERR_RANGE;
        }
        if ((f->end != FCSIM_END_MIN && f->end != FCSIM_END_MAX) || f->sw > FCSIM_SWITCH_MISSING) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        return FC_OK;
    case FCSIM_FAULT_POWER_LOSS_FLASH:
        return f->value <= INT64_MAX ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FCSIM_FAULT_POWER_LOSS_ERASE:
        return f->value >= 1 && f->value <= INT64_MAX ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FCSIM_FAULT_SEED:
    case FCSIM_FAULT_UNPLUG:
    case FCSIM_FAULT_REPLUG:
    case FCSIM_FAULT_RESET:
    case FCSIM_FAULT_POWER_LOSS:
        return FC_OK;
    }
    return FC_ERR_INVALID_ARGUMENT;
}

static void set_link(struct board *b, const struct fcsim_fault *f)
{
    struct link_faults *dirs[2] = {&b->link_out, &b->link_in};
    for (unsigned i = 0; i < 2; i++) {
        if (!(f->dir & (i == 0 ? FCSIM_DIR_OUT : FCSIM_DIR_IN))) {
            continue;
        }
        if (f->kind == FCSIM_FAULT_LINK_DROP) {
            dirs[i]->p_drop = f->probability;
        } else {
            dirs[i]->p_corrupt = f->probability;
        }
    }
}

static void apply(struct board *b, const struct fcsim_fault *f)
{
    switch (f->kind) {
    case FCSIM_FAULT_SEED:
        sim_prng_seed(&b->prng, f->value);
        return;
    case FCSIM_FAULT_LINK_DROP:
    case FCSIM_FAULT_LINK_CORRUPT:
        set_link(b, f);
        return;
    case FCSIM_FAULT_MISSED_STEPS:
        b->axis[f->axis].missed_fraction = f->probability;
        return;
    case FCSIM_FAULT_SWITCH:
        limit_switch_set_fault(&b->sw[f->axis][f->end], f->sw, b->axis[f->axis].steps, b->clock.now_ns);
        board_input_changed(b);
        return;
    case FCSIM_FAULT_UNPLUG:
        board_unplug(b);
        return;
    case FCSIM_FAULT_REPLUG:
        board_replug(b);
        return;
    case FCSIM_FAULT_RESET:
        board_reset(b);
        return;
    case FCSIM_FAULT_POWER_LOSS:
        board_power_cycle(b);
        return;
    case FCSIM_FAULT_POWER_LOSS_FLASH:
        b->flash.cut_after_bytes = (int64_t)f->value;
        return;
    case FCSIM_FAULT_POWER_LOSS_ERASE:
        b->flash.cut_at_erase = (int64_t)f->value;
        return;
    }
}

static void arm_next(struct board *b)
{
    if (b->n_sched == 0) {
        vclock_disarm(&b->clock, VCLOCK_FAULT);
    } else {
        vclock_arm(&b->clock, VCLOCK_FAULT, b->sched[0].at_us * 1000u);
    }
}

int board_inject(struct board *b, const struct fcsim_fault *f)
{
    if (f->at_us == FCSIM_NOW || f->at_us <= b->clock.now_ns / 1000u) {
        apply(b, f);
        return FC_OK;
    }
    if (b->n_sched >= BOARD_MAX_SCHEDULED) {
        return FC_ERR_NO_MEMORY;
    }
    size_t i = b->n_sched;
    while (i > 0 && b->sched[i - 1].at_us > f->at_us) { /* stable: equal times keep their order */
        b->sched[i] = b->sched[i - 1];
        i--;
    }
    b->sched[i] = *f;
    b->n_sched++;
    arm_next(b);
    return FC_OK;
}

void board_apply_due(struct board *b)
{
    while (b->n_sched > 0 && b->sched[0].at_us * 1000u <= b->clock.now_ns) {
        struct fcsim_fault f = b->sched[0];
        memmove(b->sched, b->sched + 1, (b->n_sched - 1) * sizeof b->sched[0]);
        b->n_sched--;
        apply(b, &f);
    }
    arm_next(b);
}
