/* Where the HDR merge's time goes: the merge of 5 frames of 4000 × 3000 16-bit (1 thread, the kernel chosen for this
 * CPU) against (a) memcpy of its input bytes (the baseline) and (b) a pass with the merge's own memory
 * traffic and no arithmetic — every frame, the three float maps and the defect map read once, both float outputs
 * written once with ordinary stores, as the merge does — all interleaved in one process, thread CPU time.
 * (b) ÷ (a) is the floor any merge reading these inputs has on this machine; merge ÷ (b) is what its arithmetic adds.
 * Every buffer — frames, their copies, the calibration's maps and the outputs — is allocated the same way (2 MiB
 * aligned, advised as transparent huge pages, zeroed, so faulted in before the first round): memcpy on huge pages
 * runs about 20 % faster than on 4 KiB pages here, and a baseline on other pages than the merge's is not a ratio.
 *
 * Run:  build/default/bench/hdr/bench_merge_traffic [rounds (default 9)] [width height]
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, CLOCK_THREAD_CPUTIME_ID */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_camera.h"
#include "common/big_alloc.h"
#include "filtercam/calib.h"
#include "filtercam/hdr.h"

#define FRAMES 5

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

/* The merge's traffic: 8 pixels per step, every input read once, both outputs written once. */
__attribute__((target("avx2"))) static void traffic_pass(const fc_calibration *cal, const fc_hdr_frame *fr, float *irr,
                                                         float *var, size_t n)
{
    for (size_t k = 0; k + 8 <= n; k += 8) {
        __m256 x = _mm256_add_ps(_mm256_loadu_ps(cal->black + k), _mm256_loadu_ps(cal->dark_rate + k));
        x = _mm256_add_ps(x, _mm256_loadu_ps(cal->flat + k));
        x = _mm256_add_ps(
            x, _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64((const __m128i *)(cal->defect + k)))));
        for (int i = 0; i < FRAMES; ++i) {
            const __m128i c = _mm_loadu_si128((const __m128i *)(fr[i].data + k));
            x = _mm256_add_ps(x, _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(c)));
        }
        _mm256_storeu_ps(irr + k, x);
        _mm256_storeu_ps(var + k, x);
    }
}
#define HAVE_TRAFFIC_PASS 1
#else
#define HAVE_TRAFFIC_PASS 0
#endif

static uint64_t g_state = 0x9E3779B97F4A7C15ull;

static double uniform(void) /* xorshift64*, [0, 1) */
{
    g_state ^= g_state >> 12;
    g_state ^= g_state << 25;
    g_state ^= g_state >> 27;
    return (double)((g_state * 0x2545F4914F6CDD1Dull) >> 11) * 0x1.0p-53;
}

static double normal(void) /* Irwin–Hall: the sum of 12 uniforms − 6 (fast; this is timing data, not statistics) */
{
    double s = -6.0;
    for (int i = 0; i < 12; ++i) {
        s += uniform();
    }
    return s;
}

int main(int argc, char **argv)
{
    const int rounds = argc > 1 ? atoi(argv[1]) : 9;
    const uint32_t w = argc > 3 ? (uint32_t)atoi(argv[2]) : 4000, h = argc > 3 ? (uint32_t)atoi(argv[3]) : 3000;
    const size_t n = (size_t)w * h;
    fc_calibration cal;
    if (rounds < 1 || fc_calibration_init(&cal, w, h, 256.0) != FC_OK) {
        fprintf(stderr, "usage: bench_merge_traffic [rounds ≥ 1] [width height]\n");
        return 2;
    }
    cal.gain = 2.0;
    cal.read_noise = 3.0;
    cal.saturation = 60000.0;
    /* each frame its own buffer, as a camera's or numpy's are */
    uint16_t *data[FRAMES], *copy[FRAMES];
    int alloc_ok = 1;
    for (int i = 0; i < FRAMES; ++i) {
        data[i] = big_alloc_zeroed(n * sizeof *data[i]);
        copy[i] = big_alloc_zeroed(n * sizeof *copy[i]);
        alloc_ok &= data[i] && copy[i];
    }
    float *phi = malloc(n * sizeof *phi), *irr = big_alloc_zeroed(n * sizeof *irr),
          *var = big_alloc_zeroed(n * sizeof *var);
    double *t_copy = malloc(3 * (size_t)rounds * sizeof(double)), *t_merge = t_copy + rounds,
           *t_pass = t_merge + rounds;
    if (!alloc_ok || !phi || !irr || !var || !t_copy) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }
    /* The scene of bench_merge.py: irradiance log-uniform over 5 decades, exposures 0.1 ms · 8^i. */
    for (size_t j = 0; j < n; ++j) {
        phi[j] = (float)pow(10.0, 3.0 + 5.0 * uniform());
        cal.black[j] = (float)(256.0 + 6.0 * normal());
        cal.dark_rate[j] = (float)(40.0 * (0.5 + uniform()));
        cal.flat[j] = (float)(1.0 + 0.01 * normal());
    }
    fc_hdr_frame frames[FRAMES];
    for (int i = 0; i < FRAMES; ++i) {
        const double t = 1e-4 * pow(8.0, i);
        uint16_t *f = data[i];
        for (size_t j = 0; j < n; ++j) {
            const double mean = cal.flat[j] * phi[j] * t + cal.dark_rate[j] / cal.gain * t;
            const double e = fmin(mean + sqrt(mean) * normal(), 30000.0);
            const double v = rint(cal.black[j] + cal.gain * e + cal.read_noise * normal());
            f[j] = (uint16_t)fmin(fmax(v, 0.0), 65535.0);
        }
        frames[i] = (fc_hdr_frame){f, w, t};
    }
    fc_hdr_options opt;
    fc_hdr_options_default(&opt);
    char err[256];
    for (int r = 0; r < rounds; ++r) {
        double t0 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
        for (int i = 0; i < FRAMES; ++i) {
            memcpy(copy[i], data[i], n * sizeof *copy[i]);
        }
        double t1 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
        if (fc_hdr_merge(&cal, frames, FRAMES, &opt, irr, var, w, NULL, err, sizeof err) != FC_OK) {
            fprintf(stderr, "merge: %s\n", err);
            return 1;
        }
        double t2 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
#if HAVE_TRAFFIC_PASS
        traffic_pass(&cal, frames, irr, var, n);
#endif
        double t3 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
        t_copy[r] = t1 - t0;
        t_merge[r] = t2 - t1;
        t_pass[r] = t3 - t2;
    }
    const double mc = bench_min(t_copy, rounds), mm = bench_min(t_merge, rounds), mp = bench_min(t_pass, rounds);
    printf("HDR merge of %d frames of %u x %u 16-bit (%.0f MB in), 1 thread, thread CPU time, best of %d "
           "interleaved rounds (and the median of the per-round ratios)\n",
           FRAMES, w, h, FRAMES * n * 2 / 1e6, rounds);
    printf("  memcpy of the input        %7.1f ms\n", mc * 1e3);
    printf("  merge                      %7.1f ms = %5.2fx memcpy (median %5.2fx)\n", mm * 1e3, mm / mc,
           bench_interleaved_ratio(t_merge, t_copy, rounds));
    if (HAVE_TRAFFIC_PASS) {
        printf("  the merge's traffic alone  %7.1f ms = %5.2fx memcpy (median %5.2fx); merge = %5.2fx of it\n",
               mp * 1e3, mp / mc, bench_interleaved_ratio(t_pass, t_copy, rounds), mm / mp);
    } else {
        printf("  the merge's traffic alone: not built (x86-64 GCC/Clang only)\n");
    }
    fc_calibration_free(&cal);
    for (int i = 0; i < FRAMES; ++i) {
        free(data[i]);
        free(copy[i]);
    }
    free(phi);
    free(irr);
    free(var);
    free(t_copy);
    return 0;
}
