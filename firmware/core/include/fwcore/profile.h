/* profile.h — rest-to-rest trapezoidal step profiles in integer timer ticks: planning (main loop) and stepping (ISR).
 * SPDX-License-Identifier: MIT
 *
 * One axis moves D steps from rest to rest with acceleration a (steps/s^2) and cruise speed v (steps/s); the step
 * timer counts f ticks/s. The continuous profile x(t) is the textbook trapezoid (triangle when D is too short to
 * reach v); step k (1..D) is emitted when x(t) reaches k. The profile is given by two numbers:
 *
 *   K = 2 f^2 / a   ticks^2 per step, an integer (the planner rounds it up: the acceleration is never above a);
 *   P = f / v       ticks per step at cruise, in 32.32 fixed point (so that the axes of a coordinated move can be
 *                   given exactly proportional speeds; the planner makes floor(P) >= the axis's integer minimum
 *                   period, so no single step interval is ever shorter than the configured maximum rate allows).
 *
 * With x_a = K / (4 P^2) (steps to reach v) and T_a = K / (2 P) (ticks to reach v), in exact arithmetic:
 *   accel  (k <= x_a):                t_k = sqrt(k K)
 *   cruise:                           t_k = T_a / 2 + k P
 *   decel  (m = D - k < x_a):         t_k = T_a + D P - sqrt(m K)
 *   triangle (x_a > D/2):             t_k = sqrt(k K) for k <= D/2, else sqrt(2 D K) - sqrt((D - k) K)
 * The generator emits floor() of the accel and cruise times and floor(first term) - floor(sqrt) in the decel
 * phase, i.e. every step lies within one tick of the analytic profile, and every interval is >= floor(P).
 *
 * In the interrupt the square roots are computed incrementally: the radicand changes by exactly K per step and
 * the previous root plus (minus) the previous interval bounds the next root from above, from which one Newton
 * step with a 32-bit division usually lands exactly (profile_isqrt_down). Cruise steps cost one 64-bit add. No
 * floating point anywhere, so the host tests reproduce the target's step times bit for bit.
 *
 * Limits (checked by profile_plan): 1 <= P < 2^31 ticks; K <= 2^62; T_a < 2^31 ticks (the time to reach cruise
 * speed is below 22 s at 96 MHz); 1 <= D < 2^31. Relative times are kept modulo 2^32 (a move may last longer than
 * the 32-bit timer period; only differences between consecutive steps, < 2^31, matter).
 */
#ifndef FWCORE_PROFILE_H
#define FWCORE_PROFILE_H

#include <stdbool.h>
#include <stdint.h>

/** Largest acceleration-phase duration in ticks accepted by profile_plan (the generator keeps times in 32 bits). */
#define PROFILE_MAX_TA     0x7FFFFFFFu
/** Largest integer minimum period profile_params returns (the HAL promises arming up to 2^30 ahead). */
#define PROFILE_MAX_PERIOD (1u << 30)
/** Largest K (ticks^2 per step) profile_params returns; keeps the first interval sqrt(K) <= 2^30. */
#define PROFILE_MAX_K      (1ull << 60)
/** Largest K and cruise period (32.32) profile_plan accepts (coordinated moves scale slow axes up to these). */
#define PROFILE_PLAN_MAX_K (1ull << 62)
#define PROFILE_PLAN_MAX_P (0x7FFFFFFFull << 32)
/** One tick in 32.32 fixed point. */
#define PROFILE_ONE        (1ull << 32)

/** Result of profile_plan / profile_params. */
enum profile_result {
    PROFILE_OK = 0,
    PROFILE_ESLOW = -1,  /**< cruise period above PROFILE_MAX_PERIOD (speed too low for the timer) */
    PROFILE_EACCEL = -2, /**< K above PROFILE_MAX_K or T_a >= 2^31 (acceleration too low for this speed) */
    PROFILE_ERANGE = -3  /**< zero speed/acceleration/steps, or D >= 2^31, or timer frequency out of range */
};

/** Phases of the generator. */
enum profile_phase { PROFILE_DONE = 0, PROFILE_ACCEL = 1, PROFILE_CRUISE = 2, PROFILE_DECEL = 3 };

/** A planned rest-to-rest move of one axis (constants, written by the main loop before the move starts). */
struct profile {
    uint32_t steps;        /**< D */
    uint32_t period_min;   /**< floor(P): the shortest step interval of the whole profile */
    uint64_t period;       /**< P, ticks per step at cruise, 32.32 */
    uint64_t k;            /**< K, ticks^2 per step */
    uint64_t t_accel;      /**< T_a = K / (2P), 32.32 (also used to re-plan the deceleration on a stop) */
    uint64_t cruise_first; /**< time of the first cruise step, 32.32: T_a/2 + (n_accel + 1) P */
    uint32_t n_accel;      /**< steps in the acceleration phase */
    uint32_t n_cruise;     /**< steps in the cruise phase (0 for a triangle) */
    uint32_t n_decel;      /**< steps in the deceleration phase (>= 1: the last step is at t_end) */
    uint32_t r_first;      /**< floor(sqrt(K)): time of step 1 when n_accel > 0 */
    uint32_t t_end;        /**< floor of the decel reference time (T_a + D P, or sqrt(2 D K) for a triangle) */
    uint32_t r_decel;      /**< floor(sqrt((n_decel - 1) K)): root of the first decel step */
};

/** Per-axis generator state while a move runs. Owned by the step ISR once the move has started (see stepper.h). */
struct profile_gen {
    uint32_t next;  /**< time of the next step, relative to the move start (ticks, modulo 2^32) */
    uint32_t left;  /**< steps left in the current phase, including the next one */
    uint32_t r;     /**< accel/decel: floor(sqrt(m)) of the next step */
    uint32_t g;     /**< last interval between roots (upper-bound hint for the next root) */
    uint32_t t_end; /**< decel reference time (relative) */
    uint64_t m;     /**< accel: k K of the next step; decel: m K; cruise: its time in 32.32 */
    uint8_t phase;  /**< enum profile_phase */
};

/** floor(sqrt(m)) given an upper bound `s` >= floor(sqrt(m)) (exact for any s; fast when s is close). */
uint32_t profile_isqrt_down(uint64_t m, uint32_t s);

/** floor(sqrt(m)) without a hint (main loop). */
uint32_t profile_isqrt64(uint64_t m);

/** Integer minimum period and K of one axis for speed v and acceleration a given as rationals num/den steps/s
 *  (resp. steps/s^2): *period = ceil(f den_v / num_v) ticks, *k = ceil(2 f^2 den_a / num_a). Returns
 *  enum profile_result (f must be 1..100 MHz). */
int profile_params(uint32_t timer_hz, uint64_t v_num, uint64_t v_den, uint64_t a_num, uint64_t a_den, uint32_t *period,
                   uint64_t *k);

/** Plan D = steps (>= 1) with cruise period `period` (32.32) and K. Returns enum profile_result. */
int profile_plan(struct profile *p, uint32_t steps, uint64_t period, uint64_t k);

/** Load the generator for profile p: gen->next is the (relative) time of step 1. */
void profile_start(struct profile_gen *gen, const struct profile *p);

/** Advance past the step just emitted: compute the next step's time, or set phase PROFILE_DONE after the last.
 *  [ISR] The hot path of the step interrupt. */
void profile_advance(struct profile_gen *gen, const struct profile *p);

/** Turn the remaining motion into the shortest deceleration to rest that keeps the already scheduled next step
 *  (STOP, host watchdog, homing switch). Returns the number of steps that will still be emitted. [ISR] */
uint32_t profile_stop(struct profile_gen *gen, const struct profile *p);

#endif /* FWCORE_PROFILE_H */
