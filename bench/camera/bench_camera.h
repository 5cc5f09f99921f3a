/* Timing helpers of the camera benchmarks: per-thread CPU time and wall time, best-of-N and interleaved ratios.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_BENCH_CAMERA_H
#define FILTERCAM_BENCH_CAMERA_H

#include <stdlib.h>
#include <time.h>

static inline double bench_seconds(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static inline double bench_min(const double *v, int n)
{
    double m = v[0];
    for (int i = 1; i < n; i++) {
        m = v[i] < m ? v[i] : m;
    }
    return m;
}

/* Median of the per-round ratios a[i] / b[i] (the rounds ran interleaved: a, b, a, b, …). */
static inline double bench_interleaved_ratio(const double *a, const double *b, int n)
{
    double *r = malloc((size_t)n * sizeof *r);
    if (!r) {
        return 0;
    }
    for (int i = 0; i < n; i++) {
        r[i] = a[i] / b[i];
    }
    qsort(r, (size_t)n, sizeof *r, bench_cmp_double);
    const double med = n % 2 ? r[n / 2] : 0.5 * (r[n / 2 - 1] + r[n / 2]);
    free(r);
    return med;
}

#endif
