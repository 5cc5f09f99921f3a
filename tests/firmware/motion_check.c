/* motion_check.c — analytic trapezoid reference and step-log checks (see motion_check.h).
 * SPDX-License-Identifier: MIT */
#include "motion_check.h"

#include <math.h>

static uint64_t ceil_div128(unsigned __int128 n, unsigned __int128 d)
{
    return (uint64_t)((n + d - 1) / d);
}

void mc_axis(struct mc_axis *m, uint32_t hz, uint64_t spm_milli, uint32_t v_um_s, uint32_t a_um_s2)
{
    unsigned __int128 f = hz;
    m->period = ceil_div128(f * 1000000u, (unsigned __int128)v_um_s * spm_milli);
    uint64_t k = ceil_div128(2 * f * f * 1000000u, (unsigned __int128)a_um_s2 * spm_milli);
    m->v = (long double)hz / (long double)m->period;
    m->a = 2.0L * hz * (long double)hz / (long double)k;
}

void mc_line(struct mc_axis out[HAL_MAX_AXES], uint32_t hz, const uint32_t d[HAL_MAX_AXES],
             const uint64_t spm_milli[HAL_MAX_AXES], const uint32_t v_um_s[HAL_MAX_AXES],
             const uint32_t a_um_s2[HAL_MAX_AXES])
{
    unsigned __int128 f = hz, pi = 0, kd = 0, sum_d = 0;
    uint64_t kappa[HAL_MAX_AXES] = {0};
    int j = -1;
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if (d[a] == 0) {
            continue;
        }
        uint64_t q = ceil_div128(f * 1000000u, (unsigned __int128)v_um_s[a] * spm_milli[a]);
        kappa[a] = ceil_div128(2 * f * f * 1000000u, (unsigned __int128)a_um_s2[a] * spm_milli[a]);
        if ((unsigned __int128)q * d[a] > pi) {
            pi = (unsigned __int128)q * d[a];
        }
        sum_d += d[a];
        if ((unsigned __int128)kappa[a] * d[a] > kd) {
            kd = (unsigned __int128)kappa[a] * d[a];
            j = (int)a;
        }
    }
    unsigned __int128 pi_agg = (f * sum_d + FW_MAX_AGGREGATE_RATE - 1) / FW_MAX_AGGREGATE_RATE;
    if (pi_agg > pi) {
        pi = pi_agg; /* the axes together stay at or below FW_MAX_AGGREGATE_RATE */
    }
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        out[a].period = 0;
        out[a].v = out[a].a = 0;
        if (d[a] == 0 || j < 0) {
            continue;
        }
        uint64_t k = ceil_div128((unsigned __int128)kappa[j] * d[j], d[a]);
        out[a].period = (uint64_t)(pi / d[a]);
        out[a].v = (long double)hz * d[a] / (long double)pi;
        out[a].a = 2.0L * hz * (long double)hz / (long double)k;
    }
}

long double mc_line_deviation(const struct thal *t, size_t from, size_t to, const uint32_t d[HAL_MAX_AXES])
{
    int64_t pos[HAL_MAX_AXES] = {0};
    long double worst = 0;
    for (size_t i = from; i < to;) {
        uint64_t tick = t->log[i].tick;
        unsigned stepped = 0;
        for (; i < to && t->log[i].tick == tick; i++) {
            pos[t->log[i].axis] += t->log[i].dir;
            stepped |= 1u << t->log[i].axis;
        }
        for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
            if (!(stepped & (1u << a)) || d[a] == 0) {
                continue;
            }
            long double ua = fabsl((long double)pos[a]) / d[a];
            for (unsigned b = 0; b < HAL_MAX_AXES; b++) {
                if (b == a || d[b] == 0) {
                    continue;
                }
                long double dev = fabsl(fabsl((long double)pos[b]) - ua * d[b]);
                worst = dev > worst ? dev : worst;
            }
        }
    }
    return worst;
}

uint64_t mc_rand(uint64_t *state, uint64_t n)
{
    uint64_t x = *state;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    *state = x;
    return x % n;
}

long double mc_time(const struct mc_axis *m, uint32_t hz, uint32_t D, uint32_t k)
{
    long double f = hz, a = m->a, v = m->v, d = D, xa = v * v / (2 * a);
    if (xa <= d / 2) {
        long double ta = v / a * f;
        if (k <= xa) {
            return sqrtl(2 * k / a) * f;
        }
        if (d - k <= xa) {
            return ta + d * f / v - sqrtl(2 * (d - k) / a) * f;
        }
        return ta / 2 + k * f / v;
    }
    if (k <= d / 2) {
        return sqrtl(2 * k / a) * f;
    }
    return 2 * sqrtl(d / a) * f - sqrtl(2 * (d - k) / a) * f;
}

struct mc_result mc_check(const struct thal *t, size_t from, size_t to, unsigned axis, const struct mc_axis *m)
{
    struct mc_result r = {0, 0, 0, UINT64_MAX, 0, 0};
    for (size_t i = from; i < to; i++) {
        if (t->log[i].axis == axis) {
            r.steps++;
            r.net += t->log[i].dir;
        }
    }
    uint32_t D = (uint32_t)(r.net < 0 ? -r.net : r.net);
    long double t1 = mc_time(m, t->hz, D, 1);
    uint32_t k = 0;
    uint64_t prev = 0;
    for (size_t i = from; i < to; i++) {
        if (t->log[i].axis != axis) {
            continue;
        }
        k++;
        uint64_t tick = t->log[i].tick;
        if (k == 1) {
            r.first = tick;
        } else {
            uint64_t iv = tick - prev;
            r.min_interval = iv < r.min_interval ? iv : r.min_interval;
            long double e = fabsl((long double)(tick - r.first) - (mc_time(m, t->hz, D, k) - t1));
            r.worst = e > r.worst ? e : r.worst;
        }
        prev = tick;
        r.last = tick;
    }
    return r;
}
