/* The reconstruction's exact and approximate mode on the same scan and plan, alternated in one process with a
 * memcpy of the input bytes (the baseline): bench_reconstruct.py times each mode in its own set of rounds,
 * seconds apart, so a difference between the modes there is partly the machine's load; here every round runs
 * memcpy, exact, approximate in turn. The scan is bench_reconstruct.py's: 8 × 8 heads of 480 × 640 float32,
 * h/p = 100 pixels, outputs at the heads, preallocated outputs, 1 thread, CPU time of the process.
 * Prints per mode the best time, best ÷ best memcpy and the median of the per-round ratios.
 *
 * Run:  build/default/bench/optics/bench_recon_modes [basis (default bspline3)] [var: 0|1 (default 0)] [rounds (11)]
 * SPDX-License-Identifier: MIT */
#define _ISOC11_SOURCE
#define _POSIX_C_SOURCE 200809L /* clock_gettime, CLOCK_PROCESS_CPUTIME_ID */

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "filtercam/basis.h"
#include "filtercam/reconstruct.h"

#define HEADS      8
#define MAX_ROUNDS 64

static double cpu_seconds(void)
{
    struct timespec t;
    (void)clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    fc_basis_kind basis = FC_BASIS_BSPLINE3;
    const int with_var = argc > 2 && atoi(argv[2]) != 0;
    const int rounds = argc > 3 ? atoi(argv[3]) : 11;
    if ((argc > 1 && fc_basis_from_name(argv[1], &basis) != FC_OK) || rounds < 1 || rounds > MAX_ROUNDS) {
        fprintf(stderr, "usage: %s [box|hat|bell|bspline2|bspline3] [0|1] [rounds 1..%d]\n", argv[0], MAX_ROUNDS);
        return 2;
    }
    const fc_scan_geometry g = {
        .h = 0.3, .d = 20.0, .nx = HEADS, .ny = HEADS, .pitch_x = 0.003, .pitch_y = 0.003, .width = 640, .height = 480};
    const size_t n = (size_t)HEADS * HEADS * (size_t)g.height * (size_t)g.width, bytes = n * sizeof(float);
    float *buf[6];
    for (int k = 0; k < 6; ++k) { /* images, variance, outputs, their variance, the two memcpy targets */
        buf[k] = aligned_alloc(64, bytes);
        if (!buf[k]) {
            fprintf(stderr, "out of memory\n");
            return 1;
        }
        memset(buf[k], 0, bytes); /* every page touched before the timing */
    }
    uint64_t s = 0x9E3779B97F4A7C15ull;
    for (size_t i = 0; i < n; ++i) { /* values in [0.5, 1.5), variances in [1e-4, 2e-4) as bench_reconstruct.py */
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        const float u = (float)((s * 0x2545F4914F6CDD1Dull) >> 40) * 0x1.0p-24f;
        buf[0][i] = 0.5f + u;
        buf[1][i] = 1e-4f * (1.0f + u);
    }
    const fc_view4f e = {buf[0], {HEADS, HEADS, g.height, g.width}, {n / HEADS, n / HEADS / HEADS, g.width, 1}};
    const fc_view4f v = {buf[1], {HEADS, HEADS, g.height, g.width}, {n / HEADS, n / HEADS / HEADS, g.width, 1}};
    fc_view4f_mut o = {buf[2], {HEADS, HEADS, g.height, g.width}, {n / HEADS, n / HEADS / HEADS, g.width, 1}};
    fc_view4f_mut ov = {buf[3], {HEADS, HEADS, g.height, g.width}, {n / HEADS, n / HEADS / HEADS, g.width, 1}};
    fc_recon_params p[2];
    for (int m = 0; m < 2; ++m) {
        if (fc_recon_default_params(&g, &p[m]) != FC_OK || fc_dual_default_spec(basis, &p[m].dual) != FC_OK) {
            fprintf(stderr, "parameters refused\n");
            return 1;
        }
        p[m].basis = basis;
        p[m].mode = m ? FC_RECON_APPROX : FC_RECON_EXACT;
    }
    static double t_copy[MAX_ROUNDS], t_mode[2][MAX_ROUNDS];
    for (int r = 0; r < rounds; ++r) {
        double t0 = cpu_seconds();
        memcpy(buf[4], buf[0], bytes);
        if (with_var) {
            memcpy(buf[5], buf[1], bytes);
        }
        t_copy[r] = cpu_seconds() - t0;
        for (int m = 0; m < 2; ++m) {
            t0 = cpu_seconds();
            const fc_result rc = fc_reconstruct(&g, &p[m], &e, with_var ? &v : NULL, &o, with_var ? &ov : NULL);
            t_mode[m][r] = cpu_seconds() - t0;
            if (rc != FC_OK) {
                fprintf(stderr, "fc_reconstruct: %s\n", fc_result_name(rc));
                return 1;
            }
        }
    }
    double best_copy = t_copy[0];
    for (int r = 1; r < rounds; ++r) {
        best_copy = t_copy[r] < best_copy ? t_copy[r] : best_copy;
    }
    printf("%s%s, %d rounds: memcpy %.1f ms (best)\n", fc_basis_name(basis), with_var ? " +var" : "", rounds,
           best_copy * 1e3);
    for (int m = 0; m < 2; ++m) {
        double best = t_mode[m][0], ratio[MAX_ROUNDS];
        for (int r = 0; r < rounds; ++r) {
            best = t_mode[m][r] < best ? t_mode[m][r] : best;
            ratio[r] = t_mode[m][r] / t_copy[r];
        }
        qsort(ratio, (size_t)rounds, sizeof ratio[0], by_value);
        printf("  %-6s %6.1f ms  %.2fx memcpy  median %.2fx\n", m ? "approx" : "exact", best * 1e3, best / best_copy,
               ratio[rounds / 2]);
    }
    for (int k = 0; k < 6; ++k) {
        free(buf[k]);
    }
    return 0;
}
