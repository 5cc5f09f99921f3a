/* SPDX-License-Identifier: MIT */
/* Clock synchronisation (internal to the device layer): map the controller's microsecond clock to host
 * CLOCK_MONOTONIC with an error bound. The one clock estimator of the project; PROTOCOL.md §7 states what it must do.
 */
#ifndef FILTERCAM_SRC_DEVICE_CLOCKSYNC_H
#define FILTERCAM_SRC_DEVICE_CLOCKSYNC_H

#include <stddef.h>
#include <stdint.h>

#include "fcproto/codes.h"
#include "filtercam/gantry.h"

/*
 * Model. Each request/response round trip gives a sample: the host sent at h0, received at h1 (both host
 * CLOCK_MONOTONIC µs) and the response carries the device clock d (µs) read while handling the request,
 * i.e. at some host instant in [h0, h1]. Taking the midpoint m = (h0 + h1) / 2 errs by at most rtt/2.
 * The estimator keeps the last FC_CLOCKSYNC_WINDOW samples, fits host = offset + rate * (d - d_ref) by least
 * squares over the samples whose rtt is at most twice the window's minimum (queueing only ever adds delay,
 * so the fastest round trips are the most faithful), and states the error bound of a mapped time as
 *     bound = rtt_best / 2 + max |residual of the fitted samples|
 * for device times inside the span of the fitted samples; outside it the bound grows by FCP_CLOCK_DRIFT_PPM
 * of the distance to the span (the crystals' tolerance, PROTOCOL.md §7), since the rate is known no better.
 * The rate (drift) is fitted only once the fitted samples span at least FC_CLOCKSYNC_MIN_SPAN_US of device
 * time and is clamped to 1 ± FC_CLOCKSYNC_MAX_DRIFT; before that rate = 1 and the offset comes from the best
 * sample. A device clock that runs backwards (reset) empties the window.
 *
 * Thread-safety: none; the controller client guards its estimator with its own lock.
 */
#define FC_CLOCKSYNC_WINDOW      32
#define FC_CLOCKSYNC_MIN_SPAN_US 200000
#define FC_CLOCKSYNC_MAX_DRIFT   1e-3

/** One round-trip sample (µs): host send time, host receive time, device clock in the response. */
typedef struct fc_clock_sample {
    int64_t host_send_us, host_recv_us;
    uint64_t dev_us;
} fc_clock_sample;

/** The estimator's state (treat as opaque). */
typedef struct fc_clocksync {
    fc_clock_sample ring[FC_CLOCKSYNC_WINDOW];
    size_t head, count;
    fc_clock_estimate est;
} fc_clocksync;

/** Empty the estimator (after a reconnect or a device reset). */
void fc_clocksync_reset(fc_clocksync *cs);

/** Add a sample and refit. Samples with host_recv_us < host_send_us are ignored (returns -1), else 0. */
int fc_clocksync_add(fc_clocksync *cs, const fc_clock_sample *s);

/** The current estimate (a copy). */
fc_clock_estimate fc_clocksync_estimate(const fc_clocksync *cs);

/**
 * Map a device time to host CLOCK_MONOTONIC µs; *bound_us (if not NULL) receives the stated error bound
 * (bound_us, plus the drift allowance outside the fitted span).
 * Returns 0, or -1 when no estimate exists yet.
 */
int fc_clocksync_to_host(const fc_clocksync *cs, uint64_t dev_us, int64_t *host_us, double *bound_us);

/** The inverse: a host CLOCK_MONOTONIC µs on the device clock, with the same bound. Returns 0, or -1 when no
 *  estimate exists yet or the instant lies before the device clock's zero. */
int fc_clocksync_to_device(const fc_clocksync *cs, int64_t host_us, uint64_t *dev_us, double *bound_us);

#endif
