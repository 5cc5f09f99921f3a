/* SPDX-License-Identifier: MIT */
/* Clock mapping against a synthetic device clock with known offset and drift and random link delays. */
#include <stdlib.h>

#include "check.h"
#include "device/clocksync.h"

/* Ground truth: device µs = (host µs - H0) * RATE_DEV, i.e. host = H0 + dev / RATE_DEV. */
static const double H0 = 5.0e9, RATE_DEV = 1.0 + 73e-6;

static double true_host(uint64_t dev)
{
    return H0 + (double)dev / RATE_DEV;
}

/* Exponential queueing delay with a floor, from a fixed LCG so the test is reproducible. */
static double delay_us(unsigned *state, double floor_us, double mean_extra)
{
    *state = *state * 1103515245u + 12345u;
    double u = ((*state >> 8) & 0xFFFFFF) / 16777216.0 + 1e-9;
    return floor_us - mean_extra * log(u);
}

static fc_clock_sample sample_at(double host_send, double out_delay, double in_delay)
{
    double handled = host_send + out_delay;
    fc_clock_sample s = {.host_send_us = (int64_t)host_send,
                         .host_recv_us = (int64_t)(handled + in_delay),
                         .dev_us = (uint64_t)((handled - H0) * RATE_DEV)};
    return s;
}

static void test_single_sample(void)
{
    fc_clocksync cs;
    fc_clocksync_reset(&cs);
    int64_t h;
    EXPECT(fc_clocksync_to_host(&cs, 0, &h, NULL) == -1);
    uint64_t d;
    EXPECT(fc_clocksync_to_device(&cs, 0, &d, NULL) == -1);
    fc_clock_sample s = sample_at(H0 + 1000.0, 150.0, 250.0);
    EXPECT_EQ(fc_clocksync_add(&cs, &s), 0);
    double bound;
    EXPECT_EQ(fc_clocksync_to_host(&cs, s.dev_us, &h, &bound), 0);
    EXPECT_NEAR(bound, 200.0, 1e-9); /* half the 400 µs round trip, zero residual */
    EXPECT(fabs((double)h - true_host(s.dev_us)) <= bound + 1.0);
    fc_clock_sample bad = {.host_send_us = 10, .host_recv_us = 9, .dev_us = 1};
    EXPECT_EQ(fc_clocksync_add(&cs, &bad), -1);
}

/* One sample a second (the client's default) for 5 min: the drift is found and every mapped time lies within the stated bound. */
static void test_drift_and_bound(void)
{
    fc_clocksync cs;
    fc_clocksync_reset(&cs);
    unsigned rng = 1;
    double host = H0 + 1e6;
    for (int i = 0; i < 300; i++, host += 1000000.0) {
        fc_clock_sample s = sample_at(host, delay_us(&rng, 40, 300), delay_us(&rng, 40, 300));
        EXPECT_EQ(fc_clocksync_add(&cs, &s), 0);
    }
    fc_clock_estimate e = fc_clocksync_estimate(&cs);
    EXPECT(e.valid);
    EXPECT(e.samples_used >= 2);
    EXPECT_NEAR(e.rate, 1.0 / RATE_DEV, 5e-6);
    EXPECT(e.bound_us < 400.0); /* far below the worst round trip of a few ms */
    /* Ten minutes past the last sample the bound has grown by the drift allowance and still holds. */
    {
        double t = host + 600.0e6;
        uint64_t dev = (uint64_t)((t - H0) * RATE_DEV);
        int64_t h;
        double bound;
        EXPECT_EQ(fc_clocksync_to_host(&cs, dev, &h, &bound), 0);
        EXPECT(bound >= e.bound_us + 0.9 * 600.0e6 * FCP_CLOCK_DRIFT_PPM * 1e-6);
        EXPECT(fabs((double)h - t) <= bound);
    }
    /* Device times inside the window map within the bound. */
    for (double t = host - 30.0e6; t < host; t += 123456.0) {
        uint64_t dev = (uint64_t)((t - H0) * RATE_DEV);
        int64_t h;
        double bound;
        EXPECT_EQ(fc_clocksync_to_host(&cs, dev, &h, &bound), 0);
        EXPECT(fabs((double)h - t) <= bound + 1.0);
    }
    /* The inverse: host instants inside the window and ten minutes past it land within the bound on the device
     * clock, and a round trip returns to within a microsecond. */
    for (double t = host - 30.0e6; t < host + 600.0e6; t += 7654321.0) {
        uint64_t dev = 0;
        double bound;
        EXPECT_EQ(fc_clocksync_to_device(&cs, (int64_t)t, &dev, &bound), 0);
        EXPECT(fabs((double)dev - (t - H0) * RATE_DEV) <= bound * RATE_DEV + 1.0);
        int64_t back;
        EXPECT_EQ(fc_clocksync_to_host(&cs, dev, &back, NULL), 0);
        EXPECT(fabs((double)back - t) <= 1.5);
    }
    uint64_t dev;
    EXPECT_EQ(fc_clocksync_to_device(&cs, (int64_t)(H0 - 1e6), &dev, NULL), -1); /* before the device's zero */
}

/* A sample with a huge round trip does not move the estimate. */
static void test_slow_sample_ignored(void)
{
    fc_clocksync cs;
    fc_clocksync_reset(&cs);
    double host = H0 + 1e6;
    for (int i = 0; i < 8; i++, host += 50000.0) {
        fc_clock_sample s = sample_at(host, 50, 50);
        fc_clocksync_add(&cs, &s);
    }
    fc_clock_estimate before = fc_clocksync_estimate(&cs);
    fc_clock_sample slow = sample_at(host, 20000, 50); /* 20 ms stuck in a queue on the way out */
    fc_clocksync_add(&cs, &slow);
    fc_clock_estimate after = fc_clocksync_estimate(&cs);
    EXPECT_NEAR(after.bound_us, before.bound_us, 1.0);
    EXPECT_EQ(after.samples_used, before.samples_used);
}

/* A device clock that runs backwards (device reset) starts a new estimate. */
static void test_reset(void)
{
    fc_clocksync cs;
    fc_clocksync_reset(&cs);
    fc_clock_sample a = {.host_send_us = 1000, .host_recv_us = 1100, .dev_us = 5000000};
    fc_clock_sample b = {.host_send_us = 2000, .host_recv_us = 2100, .dev_us = 1000};
    fc_clocksync_add(&cs, &a);
    fc_clocksync_add(&cs, &b);
    fc_clock_estimate e = fc_clocksync_estimate(&cs);
    EXPECT_EQ(e.samples_used, 1);
    EXPECT_EQ(e.dev_ref_us, 1000);
    EXPECT_NEAR(e.host_ref_us, 2050.0, 1e-9);
}

int main(void)
{
    test_single_sample();
    test_drift_and_bound();
    test_slow_sample_ignored();
    test_reset();
    TEST_DONE();
}
