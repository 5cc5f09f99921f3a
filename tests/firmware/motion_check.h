/* motion_check.h — checks of logged step pulses against the analytic trapezoid, shared by the firmware tests.
 * SPDX-License-Identifier: MIT */
#ifndef TESTS_FIRMWARE_MOTION_CHECK_H
#define TESTS_FIRMWARE_MOTION_CHECK_H

#include <stddef.h>
#include <stdint.h>

#include "thal.h"

/** Effective profile of an axis for speed v (um/s), acceleration a (um/s^2), steps/mm*1000 spm at timer hz,
 *  computed independently of the firmware (128-bit arithmetic): P = ceil(f/v), K = ceil(2f^2/a). */
struct mc_axis {
    uint64_t period;  /**< ticks per step at cruise */
    long double v, a; /**< effective steps/s, steps/s^2 */
};
void mc_axis(struct mc_axis *m, uint32_t hz, uint64_t spm_milli, uint32_t v_um_s, uint32_t a_um_s2);

/** Effective profiles of the axes of a straight-line move (d[a] steps, 0 = not moving), computed as
 *  PROTOCOL.md's "straight line" demands and independently of the firmware: Q_a = ceil(f/v_a),
 *  kappa_a = ceil(2f^2/a_a), PI = max(max Q_a d_a, ceil(f sum(d) / FW_MAX_AGGREGATE_RATE)), j = argmax kappa_a d_a; axis a runs at v = f d_a / PI with
 *  K_a = ceil(kappa_j d_j / d_a). */
void mc_line(struct mc_axis out[HAL_MAX_AXES], uint32_t hz, const uint32_t d[HAL_MAX_AXES],
             const uint64_t spm_milli[HAL_MAX_AXES], const uint32_t v_um_s[HAL_MAX_AXES],
             const uint32_t a_um_s2[HAL_MAX_AXES]);

/** Largest deviation from the straight line over log[from, to), in steps: for every pair of moving axes a, b,
 *  |pos_b - pos_a d_b / d_a| evaluated after each tick at which a stepped. */
long double mc_line_deviation(const struct thal *t, size_t from, size_t to, const uint32_t d[HAL_MAX_AXES]);

/** Deterministic xorshift64 draw in [0, n) from *state (n > 0). */
uint64_t mc_rand(uint64_t *state, uint64_t n);

/** Analytic time (ticks, from the move start) of step k of a D-step move. */
long double mc_time(const struct mc_axis *m, uint32_t hz, uint32_t D, uint32_t k);

/** Result of checking one axis's steps in log[from, to). */
struct mc_result {
    uint32_t steps;        /**< pulses of the axis */
    int64_t net;           /**< signed sum of their directions */
    long double worst;     /**< largest |t_k - t_1 - (T_k - T_1)| in ticks */
    uint64_t min_interval; /**< shortest interval between consecutive pulses (ticks) */
    uint64_t first, last;  /**< ticks of the first and last pulse */
};

/** Check the pulses of `axis` in log[from, to) as ONE rest-to-rest move of |net| steps with the given profile. */
struct mc_result mc_check(const struct thal *t, size_t from, size_t to, unsigned axis, const struct mc_axis *m);

#endif /* TESTS_FIRMWARE_MOTION_CHECK_H */
