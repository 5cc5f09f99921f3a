/* profile.c — integer trapezoid planning (main loop) and the incremental step-time generator (step ISR).
 * SPDX-License-Identifier: MIT */
#include "fwcore/profile.h"

#include "fwcore/wide.h"

uint32_t profile_isqrt_down(uint64_t m, uint32_t s)
{
    /* Newton from above: s' = s - floor((s^2 - m) / 2s) never drops below floor(sqrt(m)) (AM-GM), and when
     * s^2 - m < 2s the answer is s - 1. The common case (interval < ~46000 ticks) needs one 32-bit division. */
    for (;;) {
        uint64_t sq = (uint64_t)s * s;
        if (sq <= m) {
            break;
        }
        uint64_t d = sq - m;
        uint64_t q;
        if ((d >> 33) == 0) {
            q = (uint32_t)(d >> 1) / s; /* floor(floor(d/2)/s) == floor(d/(2s)) */
        } else {
            q = d / (2u * (uint64_t)s); /* slow steps only: a 64-bit division */
        }
        s -= (q != 0) ? (uint32_t)q : 1u;
    }
    /* A hint below the root would end the loop at once; correct upward (never taken with the hints below). */
    while (((uint64_t)s + 1u) * ((uint64_t)s + 1u) <= m) {
        s++;
    }
    return s;
}

uint32_t profile_isqrt64(uint64_t m)
{
    if (m == 0) {
        return 0;
    }
    /* Start from a power of two above the root: 2^ceil(bits/2). */
    unsigned bits = 0;
    for (uint64_t t = m; t != 0; t >>= 1) {
        bits++;
    }
    unsigned half = (bits + 1u) / 2u;
    uint32_t s = (half >= 32u) ? 0xFFFFFFFFu : (uint32_t)(1u << half);
    return profile_isqrt_down(m, s);
}

int profile_params(uint32_t timer_hz, uint64_t v_num, uint64_t v_den, uint64_t a_num, uint64_t a_den, uint32_t *period,
                   uint64_t *k)
{
    if (timer_hz < 1000000u || timer_hz > 100000000u || v_num == 0 || v_den == 0 || a_num == 0 || a_den == 0) {
        return PROFILE_ERANGE;
    }
    bool ok;
    uint64_t p = wide_muldiv(timer_hz, v_den, v_num, true, &ok);
    if (!ok || p > PROFILE_MAX_PERIOD) {
        return PROFILE_ESLOW;
    }
    uint64_t two_f2 = 2u * (uint64_t)timer_hz * timer_hz;
    uint64_t kk = wide_muldiv(two_f2, a_den, a_num, true, &ok);
    if (!ok || kk > PROFILE_MAX_K || kk / (2u * p) > PROFILE_MAX_TA) {
        return PROFILE_EACCEL;
    }
    *period = (uint32_t)p;
    *k = kk;
    return PROFILE_OK;
}

int profile_plan(struct profile *p, uint32_t steps, uint64_t period, uint64_t k)
{
    if (steps == 0 || steps > 0x7FFFFFFFu || period < PROFILE_ONE || period > PROFILE_PLAN_MAX_P || k == 0 ||
        k > PROFILE_PLAN_MAX_K) {
        return PROFILE_ERANGE;
    }
    bool ok;
    uint64_t t_accel = wide_muldiv(k, 1ull << 63, period, false, &ok); /* K / 2P in 32.32 */
    if (!ok || (t_accel >> 32) > PROFILE_MAX_TA) {
        return PROFILE_ERANGE;
    }
    /* 2 x_a = K / (2 P^2) = K 2^63 / period^2, as quotient and remainder (exact trapezoid/triangle decision). */
    struct wide q2, r2;
    wide_divmod(wide_shl(wide_mul(k, 1), 63), wide_mul(period, period), &q2, &r2);
    uint64_t n_a = q2.lo / 2u; /* floor(x_a) < 2^30 since T_a < 2^31 and P >= 1 */
    bool fits = q2.hi == 0 && (q2.lo < steps || (q2.lo == steps && (r2.hi | r2.lo) == 0));
    p->steps = steps;
    p->period = period;
    p->period_min = (uint32_t)(period >> 32);
    p->k = k;
    p->t_accel = t_accel;
    p->r_first = profile_isqrt64(k);
    if (fits && steps >= 2u * n_a + 1u) {
        /* Trapezoid: n_a accel steps, the rest at cruise, n_a + 1 decel steps (the last one at t_end). */
        p->n_accel = (uint32_t)n_a;
        p->n_cruise = steps - 2u * (uint32_t)n_a - 1u;
        p->n_decel = (uint32_t)n_a + 1u;
        p->cruise_first = t_accel / 2u + (n_a + 1u) * period;
        p->t_end = (uint32_t)((t_accel + (uint64_t)steps * period) >> 32); /* modulo 2^32 by design */
        p->r_decel = profile_isqrt64(n_a * k);
    } else {
        /* Triangle: the peak speed stays below v. Decel reference sqrt(2 D K) < 2 T_a < 2^32. */
        p->n_accel = steps / 2u;
        p->n_cruise = 0;
        p->n_decel = steps - p->n_accel;
        p->cruise_first = 0;
        p->t_end = profile_isqrt64(2u * (uint64_t)steps * k);
        p->r_decel = profile_isqrt64((uint64_t)(p->n_decel - 1u) * k);
    }
    return PROFILE_OK;
}

static void enter_cruise(struct profile_gen *gen, const struct profile *p)
{
    gen->phase = PROFILE_CRUISE;
    gen->left = p->n_cruise;
    gen->m = p->cruise_first;
    gen->next = (uint32_t)(gen->m >> 32);
}

/* Enter the deceleration phase with hint g (an interval not longer than the next decel interval). */
static void enter_decel(struct profile_gen *gen, const struct profile *p, uint32_t g)
{
    gen->phase = PROFILE_DECEL;
    gen->left = p->n_decel;
    gen->m = (uint64_t)(p->n_decel - 1u) * p->k;
    gen->r = p->r_decel;
    gen->g = g;
    gen->next = gen->t_end - gen->r;
}

void profile_start(struct profile_gen *gen, const struct profile *p)
{
    gen->t_end = p->t_end;
    if (p->n_accel != 0) {
        gen->phase = PROFILE_ACCEL;
        gen->left = p->n_accel;
        gen->m = p->k;
        gen->r = p->r_first;
        gen->g = p->r_first;
        gen->next = p->r_first;
    } else if (p->n_cruise != 0) {
        enter_cruise(gen, p);
    } else {
        enter_decel(gen, p, p->period_min);
    }
}

void profile_advance(struct profile_gen *gen, const struct profile *p)
{
    if (--gen->left != 0) {
        if (gen->phase == PROFILE_CRUISE) {
            gen->m += p->period;
            gen->next = (uint32_t)(gen->m >> 32);
            return;
        }
        uint32_t s;
        if (gen->phase == PROFILE_ACCEL) {
            /* Roots grow by less than the previous interval: r + g + 1 bounds the next floor root. */
            gen->m += p->k;
            s = profile_isqrt_down(gen->m, gen->r + gen->g + 1u);
            gen->g = s - gen->r;
            gen->r = s;
            gen->next = s;
        } else {
            /* Decel: roots shrink by more than the previous interval: r - g + 1 bounds the next floor root. */
            gen->m -= p->k;
            s = (gen->m == 0) ? 0u : profile_isqrt_down(gen->m, (gen->r > gen->g) ? gen->r - gen->g + 1u : gen->r);
            gen->g = gen->r - s;
            gen->r = s;
            gen->next = gen->t_end - s;
        }
        return;
    }
    if (gen->phase == PROFILE_ACCEL && p->n_cruise != 0) {
        enter_cruise(gen, p);
    } else if (gen->phase == PROFILE_ACCEL) {
        enter_decel(gen, p, gen->g);
    } else if (gen->phase == PROFILE_CRUISE) {
        enter_decel(gen, p, p->period_min);
    } else {
        gen->phase = PROFILE_DONE;
    }
}

uint32_t profile_stop(struct profile_gen *gen, const struct profile *p)
{
    switch (gen->phase) {
    case PROFILE_ACCEL: {
        /* Mirror the acceleration about the pending step k (time r_k): k more steps, the last at 2 r_k. */
        uint32_t k = p->n_accel + 1u - gen->left;
        gen->phase = PROFILE_DECEL;
        gen->t_end = 2u * gen->r;
        gen->left = k + 1u;
        return gen->left;
    }
    case PROFILE_CRUISE: {
        /* Keep the pending cruise step j as the last one: the profile of a move of D' = j + n_a + 1 steps. */
        uint32_t j = p->n_accel + (p->n_cruise - gen->left) + 1u;
        gen->t_end = (uint32_t)((p->t_accel + (uint64_t)(j + p->n_accel + 1u) * p->period) >> 32);
        gen->left = 1u;
        return 1u + p->n_decel;
    }
    case PROFILE_DECEL:
        return gen->left;
    default:
        return 0;
    }
}
