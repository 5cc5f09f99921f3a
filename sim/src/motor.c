/* motor: integrates step pulses into position; a disabled driver ignores them, a hard stop eats them.
 * SPDX-License-Identifier: MIT */
#include "motor.h"

#include <math.h>

int64_t motor_mm_to_steps(const struct motor *s, double mm)
{
    return (int64_t)llround(mm * s->steps_per_mm);
}

void motor_init(struct motor *s, const struct fcsim_axis_cfg *cfg)
{
    *s = (struct motor){0};
    s->steps_per_mm = cfg->steps_per_mm;
    s->steps = motor_mm_to_steps(s, cfg->start_mm);
    s->stop_min = motor_mm_to_steps(s, cfg->stop_min_mm);
    s->stop_max = motor_mm_to_steps(s, cfg->stop_max_mm);
    s->dir = true;
}

double motor_mm(const struct motor *s)
{
    return (double)s->steps / s->steps_per_mm;
}

bool motor_pulse(struct motor *s, struct sim_prng *prng)
{
    s->pulses++;
    if (!s->enabled) {
        return false;
    }
    if (sim_prng_chance(prng, s->missed_fraction)) {
        s->missed++;
        return false;
    }
    int64_t next = s->steps + (s->dir ? 1 : -1);
    if (next < s->stop_min || next > s->stop_max) {
        s->stalled++;
        return false;
    }
    s->steps = next;
    return true;
}

bool motor_step_pin(struct motor *s, bool level, struct sim_prng *prng)
{
    bool rising = level && !s->step_level;
    s->step_level = level;
    return rising ? motor_pulse(s, prng) : false;
}
