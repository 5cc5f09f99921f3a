/* motor: one simulated axis — step/dir/enable inputs integrated into head position, hard stops, missed steps.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_MOTOR_H
#define FCSIM_MOTOR_H

#include <stdbool.h>
#include <stdint.h>

#include "fcsim/sim.h"
#include "sim_prng.h"

/** One axis: driver inputs and the mechanics they move. */
struct motor {
    double steps_per_mm;
    int64_t steps;              /**< head position, steps from the physical origin */
    int64_t stop_min, stop_max; /**< hard stops, in steps */
    bool dir;                   /**< direction input: true = toward +mm */
    bool enabled;               /**< driver enabled */
    bool step_level;            /**< step input level (a rising edge moves one step) */
    double missed_fraction;     /**< injected: fraction of pulses the motor does not follow */
    uint64_t pulses, missed, stalled;
};

/** Set up from the axis configuration (position = start_mm rounded to a step). */
void motor_init(struct motor *s, const struct fcsim_axis_cfg *cfg);

/** Position in mm. */
double motor_mm(const struct motor *s);

/** Convert mm to the nearest step. */
int64_t motor_mm_to_steps(const struct motor *s, double mm);

/** One step pulse (rising edge) on the step input. Returns true if the head moved. */
bool motor_pulse(struct motor *s, struct sim_prng *prng);

/** Drive the step input to `level`; a rising edge is a pulse. Returns true if the head moved. */
bool motor_step_pin(struct motor *s, bool level, struct sim_prng *prng);

#endif
