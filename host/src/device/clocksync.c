/* SPDX-License-Identifier: MIT */
/* Minimum-RTT sample selection and a least-squares offset + drift fit of device time to host time. */
#include "device/clocksync.h"

#include <math.h>
#include <string.h>

void fc_clocksync_reset(fc_clocksync *cs)
{
    memset(cs, 0, sizeof *cs);
}

static const fc_clock_sample *nth(const fc_clocksync *cs, size_t i)
{
    return &cs->ring[(cs->head + i) % FC_CLOCKSYNC_WINDOW];
}

static double rtt(const fc_clock_sample *s)
{
    return (double)(s->host_recv_us - s->host_send_us);
}

static double mid(const fc_clock_sample *s)
{
    return (double)s->host_send_us + rtt(s) / 2.0;
}

/* Refit from the window: select fast samples, fit, compute the bound. */
static void refit(fc_clocksync *cs)
{
    fc_clock_estimate *e = &cs->est;
    size_t best = 0;
    for (size_t i = 1; i < cs->count; i++) {
        if (rtt(nth(cs, i)) < rtt(nth(cs, best))) {
            best = i;
        }
    }
    const fc_clock_sample *b = nth(cs, best);
    double limit = 2.0 * rtt(b) + 1.0; /* +1 µs so a zero-RTT best sample does not exclude equal ones */
    e->valid = 1;
    e->dev_ref_us = b->dev_us;
    e->best_rtt_us = rtt(b);
    /* Centred sums over the selected samples: x = device offset from ref, y = host midpoint offset from b's. */
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, xmin = 0, xmax = 0;
    for (size_t i = 0; i < cs->count; i++) {
        const fc_clock_sample *s = nth(cs, i);
        if (rtt(s) > limit) {
            continue;
        }
        double x = (double)(int64_t)(s->dev_us - b->dev_us), y = mid(s) - mid(b);
        n += 1;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        xmin = fmin(xmin, x);
        xmax = fmax(xmax, x);
    }
    e->dev_min_us = b->dev_us + (uint64_t)(int64_t)xmin;
    e->dev_max_us = b->dev_us + (uint64_t)(int64_t)xmax;
    double rate = 1.0, icpt;
    double var = sxx - sx * sx / n;
    if (xmax - xmin >= FC_CLOCKSYNC_MIN_SPAN_US && var > 0) {
        rate = (sxy - sx * sy / n) / var;
        rate = fmin(fmax(rate, 1.0 - FC_CLOCKSYNC_MAX_DRIFT), 1.0 + FC_CLOCKSYNC_MAX_DRIFT);
        icpt = (sy - rate * sx) / n;
    } else {
        icpt = 0.0; /* offset from the fastest sample alone */
    }
    e->rate = rate;
    e->host_ref_us = mid(b) + icpt;
    e->samples_used = (size_t)n;
    double res = 0;
    for (size_t i = 0; i < cs->count; i++) {
        const fc_clock_sample *s = nth(cs, i);
        if (rtt(s) > limit) {
            continue;
        }
        double x = (double)(int64_t)(s->dev_us - b->dev_us);
        res = fmax(res, fabs(mid(s) - (e->host_ref_us + rate * x)));
    }
    e->residual_us = res;
    e->bound_us = e->best_rtt_us / 2.0 + res;
}

int fc_clocksync_add(fc_clocksync *cs, const fc_clock_sample *s)
{
    if (s->host_recv_us < s->host_send_us) {
        return -1;
    }
    if (cs->count && s->dev_us < nth(cs, cs->count - 1)->dev_us) {
        fc_clocksync_reset(cs); /* the device clock went backwards: it was reset */
    }
    if (cs->count == FC_CLOCKSYNC_WINDOW) {
        cs->head = (cs->head + 1) % FC_CLOCKSYNC_WINDOW;
        cs->count--;
    }
    cs->ring[(cs->head + cs->count++) % FC_CLOCKSYNC_WINDOW] = *s;
    refit(cs);
    return 0;
}

fc_clock_estimate fc_clocksync_estimate(const fc_clocksync *cs)
{
    return cs->est;
}

/* The stated bound of a mapped time at device time dev_us: the fit's, plus the drift allowance outside its span. */
static double bound_at(const fc_clock_estimate *e, uint64_t dev_us)
{
    double outside = dev_us < e->dev_min_us   ? (double)(e->dev_min_us - dev_us)
                     : dev_us > e->dev_max_us ? (double)(dev_us - e->dev_max_us)
                                              : 0.0;
    return e->bound_us + outside * FCP_CLOCK_DRIFT_PPM * 1e-6;
}

int fc_clocksync_to_host(const fc_clocksync *cs, uint64_t dev_us, int64_t *host_us, double *bound_us)
{
    const fc_clock_estimate *e = &cs->est;
    if (!e->valid) {
        return -1;
    }
    double x = (double)(int64_t)(dev_us - e->dev_ref_us);
    *host_us = (int64_t)llround(e->host_ref_us + e->rate * x);
    if (bound_us) {
        *bound_us = bound_at(e, dev_us);
    }
    return 0;
}

int fc_clocksync_to_device(const fc_clocksync *cs, int64_t host_us, uint64_t *dev_us, double *bound_us)
{
    const fc_clock_estimate *e = &cs->est;
    if (!e->valid) {
        return -1;
    }
    double dev = (double)e->dev_ref_us + ((double)host_us - e->host_ref_us) / e->rate;
    if (dev < 0) {
        return -1;
    }
    *dev_us = (uint64_t)llround(dev);
    if (bound_us) {
        *bound_us = bound_at(e, *dev_us);
    }
    return 0;
}
