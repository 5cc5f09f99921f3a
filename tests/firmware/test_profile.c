/* The integer trapezoid generator against the analytic profile: exact step counts, every step within one tick of
 * the closed form, no interval shorter than the cruise period, deceleration on stop, and the 128-bit helpers.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "fwcore/profile.h"
#include "fwcore/wide.h"
#include "motion_check.h"

/* Analytic time (ticks) of step k of a D-step rest-to-rest trapezoid with acceleration a, cruise speed v. */
static long double exact(long double f, long double a, long double v, uint32_t D, uint32_t k)
{
    struct mc_axis m = {0, v, a};
    return mc_time(&m, (uint32_t)f, D, k);
}

/* Signed distance of a 32-bit wrapped time from a long double reference. */
static long double wrapped_err(uint32_t t, long double ref)
{
    long double e = (long double)t - fmodl(ref, 4294967296.0L);
    if (e > 2147483648.0L) {
        e -= 4294967296.0L;
    }
    if (e < -2147483648.0L) {
        e += 4294967296.0L;
    }
    return e;
}

static uint64_t g_rng = 0x9E3779B97F4A7C15ull;
static uint64_t rnd(uint64_t n)
{
    return mc_rand(&g_rng, n);
}

/* Run one profile (cruise period `pfx` in 32.32, K) to the end; check count, timing and the minimum interval.
 * Returns the worst |error| in ticks against the closed form with v = f/P, a = 2 f^2 / K. */
static long double run_plan(uint32_t f, uint64_t pfx, uint64_t K, uint32_t D)
{
    struct profile p;
    EXPECT_EQ(profile_plan(&p, D, pfx, K), PROFILE_OK);
    EXPECT_EQ(p.n_accel + p.n_cruise + p.n_decel, D);
    long double ve = (long double)f * 4294967296.0L / (long double)pfx, ae = 2.0L * f * f / (long double)K, worst = 0;
    struct profile_gen g;
    profile_start(&g, &p);
    uint32_t n = 0, prev = 0, pmin = (uint32_t)(pfx >> 32);
    while (g.phase != PROFILE_DONE && n <= D) {
        n++;
        long double e = fabsl(wrapped_err(g.next, exact(f, ae, ve, D, n)));
        worst = e > worst ? e : worst;
        if (n > 1) {
            EXPECT((uint32_t)(g.next - prev) >= pmin);
        }
        prev = g.next;
        profile_advance(&g, &p);
    }
    EXPECT_EQ(n, D);
    EXPECT(worst <= 1.0L);
    return worst;
}

/* An axis at its own limits: integer period P = ceil(f/v), K = ceil(2 f^2 / a). */
static long double run_one(uint32_t f, uint64_t v, uint64_t a, uint32_t D)
{
    uint32_t P;
    uint64_t K;
    if (profile_params(f, v, 1, a, 1, &P, &K) != PROFILE_OK) {
        return 0;
    }
    EXPECT(P * (uint64_t)v >= f);               /* cruise never faster than v */
    EXPECT(K * (long double)a >= 2.0L * f * f); /* acceleration never above a */
    return run_plan(f, (uint64_t)P << 32, K, D);
}

static void test_random_profiles(void)
{
    long double worst = 0;
    for (int i = 0; i < 1500; i++) {
        uint32_t f = rnd(2) ? 96000000u : 1000000u + (uint32_t)rnd(99000000u);
        uint64_t v = 1 + rnd(rnd(4) == 0 ? 200 : 60000), a = 1 + rnd(rnd(4) == 0 ? 500 : 400000);
        uint32_t D = 1 + (uint32_t)rnd(rnd(8) == 0 ? 300000 : 3000);
        long double w = run_one(f, v, a, D);
        worst = w > worst ? w : worst;
        /* a fractional period, as the slower axes of a coordinated move get */
        uint32_t P;
        uint64_t K;
        if (profile_params(f, v, 1, a, 1, &P, &K) == PROFILE_OK && P < (1u << 29)) {
            uint64_t pfx = ((uint64_t)P << 32) + rnd(1ull << 32) + rnd(4) * (1ull << 32);
            if (K / 2 / (pfx >> 32) < 0x7FFFFFFF) {
                w = run_plan(f, pfx, K, D);
                worst = w > worst ? w : worst;
            }
        }
    }
    EXPECT(worst <= 1.0L);
}

static void test_edges(void)
{
    /* Single steps, two steps, exactly triangular, just trapezoidal, instant cruise (huge acceleration). */
    const uint32_t f = 96000000u;
    for (uint32_t D = 1; D <= 64; D++) {
        run_one(f, 8000, 80000, D);
        run_one(f, 8000, 2000000000u, D);
        run_one(f, 100, 100, D);
    }
    /* x_a = v^2/2a = 400 steps exactly: D = 800 is the triangle touching v. */
    run_one(f, 8000, 80000, 799);
    run_one(f, 8000, 80000, 800);
    run_one(f, 8000, 80000, 801);
    /* Slowest and fastest ends the planner accepts at 1 MHz and 96 MHz. */
    run_one(1000000u, 1, 1, 5);
    run_one(96000000u, 50000, 5000000, 100000);
}

static void test_limits(void)
{
    uint32_t P;
    uint64_t K;
    EXPECT_EQ(profile_params(96000000u, 0, 1, 1, 1, &P, &K), PROFILE_ERANGE);
    EXPECT_EQ(profile_params(999999u, 1, 1, 1, 1, &P, &K), PROFILE_ERANGE);
    EXPECT_EQ(profile_params(96000000u, 1, 100, 1000, 1, &P, &K), PROFILE_ESLOW);    /* 0.01 step/s */
    EXPECT_EQ(profile_params(96000000u, 50000, 1, 1, 1000, &P, &K), PROFILE_EACCEL); /* T_a far above 2^31 */
    struct profile p;
    EXPECT_EQ(profile_plan(&p, 0, 1000ull << 32, 1000000), PROFILE_ERANGE);
    EXPECT_EQ(profile_plan(&p, 0x80000000u, 1000ull << 32, 1000000), PROFILE_ERANGE);
    EXPECT_EQ(profile_plan(&p, 10, (1ull << 32) - 1, 1000000), PROFILE_ERANGE); /* P below one tick */
    EXPECT_EQ(profile_plan(&p, 10, 1000ull << 32, PROFILE_PLAN_MAX_K + 1), PROFILE_ERANGE);
}

/* profile_stop: the pending step is kept, the rest is a deceleration no longer than the remaining plan. */
static void test_stop(void)
{
    const uint32_t f = 96000000u;
    uint32_t P;
    uint64_t K;
    EXPECT_EQ(profile_params(f, 8000, 1, 80000, 1, &P, &K), PROFILE_OK);
    uint32_t D = 20000;
    for (uint32_t at = 1; at < D; at += 37) {
        struct profile p;
        struct profile_gen g;
        EXPECT_EQ(profile_plan(&p, D, (uint64_t)P << 32, K), PROFILE_OK);
        profile_start(&g, &p);
        for (uint32_t k = 1; k < at; k++) {
            profile_advance(&g, &p);
        }
        uint32_t pending = g.next, prev = 0;
        uint32_t promised = profile_stop(&g, &p);
        EXPECT(g.next == pending);
        uint32_t n = 0, last_iv = 0;
        while (g.phase != PROFILE_DONE && n <= D) {
            if (n > 0) {
                uint32_t iv = g.next - prev;
                EXPECT(iv >= P);
                if (n > 1 && g.phase == PROFILE_DECEL) {
                    EXPECT(iv + 1 >= last_iv); /* slowing down */
                }
                last_iv = iv;
            }
            prev = g.next;
            n++;
            profile_advance(&g, &p);
        }
        EXPECT_EQ(n, promised);
        EXPECT(at - 1 + n <= D);
        /* The stop takes at most the steps a full deceleration from v needs (plus the pending one). */
        EXPECT(n <= p.n_decel + 1);
    }
}

static void test_isqrt_and_muldiv(void)
{
    for (int i = 0; i < 200000; i++) {
        uint64_t m = (i < 1000) ? (uint64_t)i : (rnd(2) ? rnd(1ull << 62) : rnd(1ull << 34));
        uint32_t r = profile_isqrt64(m);
        EXPECT((uint64_t)r * r <= m && ((uint64_t)r + 1) * ((uint64_t)r + 1) > m);
        uint32_t hint = r + (uint32_t)rnd(1000000);
        if (hint < r) {
            hint = r;
        }
        EXPECT_EQ(profile_isqrt_down(m, hint), r);
    }
    for (int i = 0; i < 100000; i++) {
        uint64_t a = rnd(UINT64_MAX), b = rnd(1ull << (rnd(64))), c = 1 + rnd(UINT64_MAX - 1);
        unsigned __int128 q = (unsigned __int128)a * b / c, rem = (unsigned __int128)a * b % c;
        bool ok;
        uint64_t fl = wide_muldiv(a, b, c, false, &ok);
        EXPECT(ok == (q <= UINT64_MAX));
        if (ok) {
            EXPECT(fl == (uint64_t)q);
        }
        uint64_t ce = wide_muldiv(a, b, c, true, &ok);
        unsigned __int128 qc = q + (rem != 0);
        EXPECT(ok == (qc <= UINT64_MAX));
        if (ok) {
            EXPECT(ce == (uint64_t)qc);
        }
    }
    bool ok;
    (void)wide_muldiv(1, 1, 0, false, &ok);
    EXPECT(!ok);
    /* 128-bit division against the compiler's */
    for (int i = 0; i < 20000; i++) {
        struct wide a = {rnd(UINT64_MAX), rnd(UINT64_MAX)}, b = {rnd(4) ? 0 : rnd(UINT64_MAX), 1 + rnd(UINT64_MAX - 1)};
        struct wide q, r;
        wide_divmod(a, b, &q, &r);
        unsigned __int128 A = ((unsigned __int128)a.hi << 64) | a.lo, B = ((unsigned __int128)b.hi << 64) | b.lo;
        EXPECT(q.hi == (uint64_t)((A / B) >> 64) && q.lo == (uint64_t)(A / B));
        EXPECT(r.hi == (uint64_t)((A % B) >> 64) && r.lo == (uint64_t)(A % B));
    }
}

int main(void)
{
    test_limits();
    test_edges();
    test_random_profiles();
    test_stop();
    test_isqrt_and_muldiv();
    TEST_DONE();
}
