/* The bracket merge against the truth of the tests' seeded sensor model (tests/common/sensor_model.h): normalised
 * residuals over 131072 pixels, saturated samples without influence, defects, threads, bad input — for each merge
 * kernel the machine has (portable, AVX2/FMA), and the two kernels against each other.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/hdr.h"
#include "sensor_model.h"

#define W      512
#define H      256
#define N      (W * H)
#define FRAMES 5

typedef struct scene {
    sm_sensor sensor;
    fc_calibration cal;
    float phi[N], black[N], dark_e[N], flat[N];
    uint16_t raw[FRAMES][N];
    double t[FRAMES];
} scene;

/* Truth: irradiance log-uniform over five decades, 1 % PRNU, ±6 DN DSNU, dark current ~ 20 e-/s; the calibration
 * is the truth (σ_R² includes the 1/12 DN² of rounding to integer codes). */
static void make_scene(scene *s, uint64_t seed)
{
    for (size_t j = 0; j < N; ++j) {
        s->phi[j] = (float)pow(10.0, 3.0 + 5.0 * sm_unit(&seed));
        s->black[j] = (float)(256.0 + 6.0 * sm_gauss(&seed));
        s->dark_e[j] = (float)(20.0 * (0.5 + sm_unit(&seed)));
        s->flat[j] = (float)(1.0 + 0.01 * sm_gauss(&seed));
    }
    s->sensor = (sm_sensor){.width = W,
                            .height = H,
                            .gain = 2.0,
                            .read_noise = 3.0,
                            .full_well = 30000,
                            .black = s->black,
                            .dark_e = s->dark_e,
                            .flat = s->flat};
    EXPECT_OK(fc_calibration_init(&s->cal, W, H, 0.0));
    s->cal.gain = 2.0;
    s->cal.read_noise = sqrt(9.0 + 1.0 / 12.0);
    s->cal.saturation = 256.0 + 2.0 * 30000 - 200.0; /* below the full-well clip level of every pixel */
    for (size_t j = 0; j < N; ++j) {
        s->cal.black[j] = s->black[j];
        s->cal.dark_rate[j] = (float)(2.0 * s->dark_e[j]);
        s->cal.flat[j] = s->flat[j];
    }
    for (int i = 0; i < FRAMES; ++i) {
        s->t[i] = 1e-4 * pow(8.0, i);
        sm_frame(&s->sensor, s->phi, s->t[i], &seed, s->raw[i]);
    }
}

/* The kernel and the number of refinements the tests run (main runs them for each). */
static fc_hdr_kernel g_kernel = FC_HDR_KERNEL_PORTABLE;
static int32_t g_refinements = 1;

static const char *kernel_name(fc_hdr_kernel k)
{
    return k == FC_HDR_KERNEL_AVX512 ? "AVX-512VL" : k == FC_HDR_KERNEL_AVX2 ? "AVX2" : "portable";
}

static fc_hdr_options options(void)
{
    fc_hdr_options opt;
    fc_hdr_options_default(&opt);
    opt.kernel = g_kernel;
    opt.refinements = g_refinements;
    return opt;
}

static void frames_of(const scene *s, fc_hdr_frame *f)
{
    for (int i = 0; i < FRAMES; ++i) {
        f[i] = (fc_hdr_frame){.data = s->raw[i], .stride = W, .exposure_s = s->t[i]};
    }
}

/* The noise model's variance of the merge at the true irradiance, over the samples the merge could use. */
static double predicted_var(const scene *s, size_t j)
{
    const fc_calibration *c = &s->cal;
    const double ga = c->gain * c->flat[j], r2 = c->read_noise * c->read_noise;
    double sum = 0;
    for (int i = 0; i < FRAMES; ++i) {
        const double sig = s->t[i] * (ga * s->phi[j] + c->dark_rate[j]), var = c->gain * sig + r2;
        const double head = c->saturation - c->black[j] - sig;
        if (s->raw[i][j] < c->saturation && head > 3.0 * sqrt(var)) {
            sum += (ga * s->t[i]) * (ga * s->t[i]) / var;
        }
    }
    return 1.0 / sum;
}

/* Normalised residuals, by the σ predicted at the truth (the estimator: mean 0 ± 0.01, variance 1 ± 0.05) and by
 * the σ the merge reports, evaluated at its estimate (variance 1 ± 0.05; its mean is skewed by about −1/(2√N_e)
 * for N_e electrons in the best frame, docs/hdr.md §2.4, so that mean is held to 0 ± 0.02). */
static void test_residuals(scene *s, float *irr, float *var)
{
    fc_hdr_frame f[FRAMES];
    frames_of(s, f);
    fc_hdr_options opt = options();
    fc_hdr_stats st;
    char err[200] = "";
    EXPECT_OK(fc_hdr_merge(&s->cal, f, FRAMES, &opt, irr, var, W, &st, err, sizeof err));
    EXPECT_EQ(st.pixels, N);
    EXPECT_EQ(st.saturated, 0);
    EXPECT_EQ(st.defective, 0);
    double sum = 0, sum2 = 0, rsum = 0, rsum2 = 0;
    for (size_t j = 0; j < N; ++j) {
        const double r = (irr[j] - s->phi[j]) / sqrt(predicted_var(s, j));
        sum += r;
        sum2 += r * r;
        const double rr = (irr[j] - s->phi[j]) / sqrt(var[j]);
        rsum += rr;
        rsum2 += rr * rr;
    }
    const double mean = sum / N, variance = sum2 / N - mean * mean;
    const double rmean = rsum / N, rvariance = rsum2 / N - rmean * rmean;
    fprintf(stderr,
            "%s kernel, normalised residuals over %d pixels: mean %.4f, variance %.4f (σ at the truth); "
            "mean %.4f, variance %.4f (reported σ)\n",
            kernel_name(g_kernel), N, mean, variance, rmean, rvariance);
    EXPECT_NEAR(mean, 0.0, 0.01);
    EXPECT_NEAR(variance, 1.0, 0.05);
    EXPECT_NEAR(rmean, 0.0, 0.02);
    EXPECT_NEAR(rvariance, 1.0, 0.05);
}

/* Every sample at or above saturation rewritten with other values: the merge must not change by a single bit. */
static void test_saturated_no_leak(scene *s, const float *irr, const float *var)
{
    size_t rewritten = 0;
    uint64_t seed = 99;
    for (int i = 0; i < FRAMES; ++i) {
        for (size_t j = 0; j < N; ++j) {
            if (s->raw[i][j] >= s->cal.saturation) {
                s->raw[i][j] = (uint16_t)(s->cal.saturation + (65535 - s->cal.saturation) * sm_unit(&seed));
                rewritten++;
            }
        }
    }
    EXPECT(rewritten > N / 2); /* the long frames are saturated over much of the image */
    fc_hdr_frame f[FRAMES];
    frames_of(s, f);
    float *irr2 = malloc(N * sizeof *irr2), *var2 = malloc(N * sizeof *var2);
    const fc_hdr_options opt = options();
    EXPECT_OK(fc_hdr_merge(&s->cal, f, FRAMES, &opt, irr2, var2, W, NULL, NULL, 0));
    EXPECT(memcmp(irr, irr2, N * sizeof *irr) == 0);
    EXPECT(memcmp(var, var2, N * sizeof *var) == 0);
    free(irr2);
    free(var2);
}

static void test_threads_identical(const scene *s, const float *irr)
{
    fc_hdr_frame f[FRAMES];
    frames_of(s, f);
    fc_hdr_options opt = options();
    opt.threads = 3;
    float *irr3 = malloc(N * sizeof *irr3);
    EXPECT_OK(fc_hdr_merge(&s->cal, f, FRAMES, &opt, irr3, NULL, W, NULL, NULL, 0));
    EXPECT(memcmp(irr, irr3, N * sizeof *irr) == 0);
    free(irr3);
}

static void test_defects_and_all_saturated(scene *s)
{
    s->cal.defect[7] = FC_DEFECT_HOT;
    for (int i = 0; i < FRAMES; ++i) {
        s->raw[i][11] = 65535;
    }
    fc_hdr_frame f[FRAMES];
    frames_of(s, f);
    float *irr = malloc(N * sizeof *irr), *var = malloc(N * sizeof *var);
    fc_hdr_stats st;
    const fc_hdr_options opt = options();
    EXPECT_OK(fc_hdr_merge(&s->cal, f, FRAMES, &opt, irr, var, W, &st, NULL, 0));
    EXPECT(isnan(irr[7]) && isinf(var[7]));
    EXPECT(isnan(irr[11]) && isinf(var[11]));
    EXPECT_EQ(st.defective, 1);
    EXPECT_EQ(st.saturated, 1);
    s->cal.defect[7] = 0;
    free(irr);
    free(var);
}

/* Underexposure is counted against the well-exposed floor, and not for pixels below the background. */
static void test_underexposed(scene *s)
{
    fc_hdr_frame f[1] = {{.data = s->raw[0], .stride = W, .exposure_s = s->t[0]}};
    float *irr = malloc(N * sizeof *irr);
    fc_hdr_options opt = options();
    fc_hdr_stats st;
    EXPECT_OK(fc_hdr_merge(&s->cal, f, 1, &opt, irr, NULL, W, &st, NULL, 0));
    /* In the shortest frame alone, pixels below 0.02·range/(g·t) e-/s are underexposed. */
    const double limit = 0.02 * (s->cal.saturation - 256.0) / (2.0 * s->t[0]);
    size_t expect = 0, near = 0;
    for (size_t j = 0; j < N; ++j) {
        expect += s->phi[j] < limit;
        near += fabs(s->phi[j] / limit - 1.0) < 0.1;
    }
    EXPECT(fabs((double)st.underexposed - (double)expect) <= (double)near);
    opt.background = 1e12;
    EXPECT_OK(fc_hdr_merge(&s->cal, f, 1, &opt, irr, NULL, W, &st, NULL, 0));
    EXPECT_EQ(st.underexposed, 0);
    free(irr);
}

/* An x86-64 kernel (g_kernel) merges whole groups of 8 pixels and hands a row's rest to the portable kernel: on a width
 * that is not a multiple of 8 every pixel must come out exactly as in a merge where it lies in a group of its kind,
 * and the two kernels must agree far inside the noise (the same estimator). */
static void test_kernels_agree(const scene *s, const float *irr_avx2, const float *irr_portable)
{
    double worst = 0;
    size_t flipped = 0;
    for (size_t j = 0; j < N; ++j) {
        const double d = fabs((double)irr_avx2[j] - irr_portable[j]) / sqrt(predicted_var(s, j));
        if (d > 1e-3) {
            flipped++;
        } else {
            worst = d > worst ? d : worst;
        }
    }
    fprintf(stderr, "%s and portable kernels differ by %.2g σ at most, except %zu pixels\n", kernel_name(g_kernel),
            worst, flipped);
    EXPECT(worst < 1e-3);
    /* A sample predicted right at the k-σ saturation threshold may be kept by one kernel and dropped by the other
     * (their running estimates differ in the last bits): a handful of pixels, never a pattern. */
    EXPECT(flipped <= N / 10000);

    enum { CW = W - 3 }; /* 509 = 63 groups of 8 + 5 */
    fc_calibration crop;
    EXPECT_OK(fc_calibration_init(&crop, CW, H, 0.0));
    crop.gain = s->cal.gain;
    crop.read_noise = s->cal.read_noise;
    crop.saturation = s->cal.saturation;
    for (size_t y = 0; y < H; ++y) {
        for (size_t x = 0; x < CW; ++x) {
            crop.black[y * CW + x] = s->cal.black[y * W + x];
            crop.dark_rate[y * CW + x] = s->cal.dark_rate[y * W + x];
            crop.flat[y * CW + x] = s->cal.flat[y * W + x];
        }
    }
    fc_hdr_frame f[FRAMES];
    frames_of(s, f); /* stride W: the crop reads the first CW columns */
    const fc_hdr_options opt = options();
    float *irr = malloc(N * sizeof *irr);
    EXPECT_OK(fc_hdr_merge(&crop, f, FRAMES, &opt, irr, NULL, W, NULL, NULL, 0));
    size_t mismatched = 0;
    for (size_t y = 0; y < H; ++y) {
        for (size_t x = 0; x < CW; ++x) {
            const float want = x < (CW & ~7u) ? irr_avx2[y * W + x] : irr_portable[y * W + x];
            mismatched += memcmp(&irr[y * W + x], &want, sizeof want) != 0;
        }
    }
    EXPECT_EQ(mismatched, 0);
    free(irr);
    fc_calibration_free(&crop);
}

/* Two frames of one exposure whose samples lie within k σ of saturation (predicted 985 ± 31 DN: s_max ≈ 909 DN
 * for 1000): the rule of docs/hdr.md §2.4 keeps a pixel's samples at its shortest unsaturated exposure, both of them
 * here, so the estimate is their mean, exactly, and its variance that of two samples of g·s + σ_R² at s = 985 DN
 * (AVX2: pass 0's estimate, which sets the weights, from the 12-bit reciprocal, docs/hdr.md §2.5). 8 pixels: one
 * AVX2 group. */
static void test_equal_exposures_kept(void)
{
    enum { PW = 8 };
    fc_calibration cal;
    EXPECT_OK(fc_calibration_init(&cal, PW, 1, 0.0));
    cal.gain = 1.0;
    cal.read_noise = 1.0;
    cal.saturation = 1000.0;
    uint16_t a[PW], b[PW];
    for (int x = 0; x < PW; ++x) {
        a[x] = 990;
        b[x] = 980;
    }
    const fc_hdr_frame f[2] = {{a, PW, 1.0}, {b, PW, 1.0}};
    const fc_hdr_options opt = options();
    float irr[PW], var[PW];
    EXPECT_OK(fc_hdr_merge(&cal, f, 2, &opt, irr, var, PW, NULL, NULL, 0));
    for (int x = 0; x < PW; ++x) {
        EXPECT_NEAR(irr[x], 985.0, 985.0 * 1e-6);
        EXPECT_NEAR(var[x], 986.0 / 2.0, 986.0 / 2.0 * 1e-3);
    }
    fc_calibration_free(&cal);
}

static void test_bad_input(scene *s)
{
    fc_hdr_frame f[FRAMES];
    frames_of(s, f);
    float *irr = malloc(N * sizeof *irr);
    char err[200] = "";
    EXPECT_EQ(fc_hdr_merge(&s->cal, f, 0, NULL, irr, NULL, W, NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "frames") != NULL);
    f[2].exposure_s = 0;
    EXPECT_EQ(fc_hdr_merge(&s->cal, f, FRAMES, NULL, irr, NULL, W, NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "frame 2") != NULL);
    frames_of(s, f);
    f[1].stride = W - 1;
    EXPECT_EQ(fc_hdr_merge(&s->cal, f, FRAMES, NULL, irr, NULL, W, NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    frames_of(s, f);
    EXPECT_EQ(fc_hdr_merge(&s->cal, f, FRAMES, NULL, irr, NULL, W - 1, NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    fc_hdr_options opt;
    fc_hdr_options_default(&opt);
    float table[1000];
    for (int z = 0; z < 1000; ++z) {
        table[z] = (float)z;
    }
    opt.response = table;
    opt.response_size = 1000;
    EXPECT_EQ(fc_hdr_merge(&s->cal, f, FRAMES, &opt, irr, NULL, W, NULL, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "response table") != NULL);
    size_t first = 0; /* the message names the first code out of range, frame by frame, row by row */
    while (s->raw[first / N][first % N] < 1000) {
        first++;
    }
    char where[80];
    snprintf(where, sizeof where, "frame %zu pixel (%zu, %zu): code %u ", first / N, first % N % W, first % N / W,
             (unsigned)s->raw[first / N][first % N]);
    EXPECT(strstr(err, where) != NULL);
    const double g = s->cal.gain;
    s->cal.gain = 0;
    EXPECT_EQ(fc_hdr_merge(&s->cal, f, FRAMES, NULL, irr, NULL, W, NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "gain") != NULL);
    s->cal.gain = g;
    free(irr);
}

/* The outputs of the kernels run before, for the ones after (the portable kernel runs first). */
typedef struct {
    float *irr_portable, *irr_avx2, *var_avx2;
} references;

/* The portable kernel's outputs are the reference of the others. The AVX2 and AVX-512VL kernels do the same
 * arithmetic (divisions for the weights and the outputs, the same 12-bit estimates for the running ones) and differ
 * only in how they hold masks: their outputs are the same bits. */
static void against_references(const scene *s, const float *irr, const float *var, references *ref)
{
    if (g_kernel == FC_HDR_KERNEL_PORTABLE) {
        memcpy(ref->irr_portable, irr, N * sizeof *irr);
        return;
    }
    test_kernels_agree(s, irr, ref->irr_portable);
    if (g_kernel == FC_HDR_KERNEL_AVX2) {
        memcpy(ref->irr_avx2, irr, N * sizeof *irr);
        memcpy(ref->var_avx2, var, N * sizeof *var);
    } else {
        EXPECT(memcmp(irr, ref->irr_avx2, N * sizeof *irr) == 0);
        EXPECT(memcmp(var, ref->var_avx2, N * sizeof *var) == 0);
    }
}

int main(void)
{
    scene *s = malloc(sizeof *s);
    float *irr = malloc(N * sizeof *irr), *var = malloc(N * sizeof *var);
    references ref = {malloc(N * sizeof *irr), malloc(N * sizeof *irr), malloc(N * sizeof *var)};
    make_scene(s, 12345);
    fc_hdr_frame f[FRAMES];
    frames_of(s, f);
    /* The kernels this CPU and build have: the portable one first, the reference of the others. */
    fc_hdr_kernel kernels[3] = {FC_HDR_KERNEL_PORTABLE};
    int n_kernels = 1;
    for (int k = FC_HDR_KERNEL_AVX2; k <= FC_HDR_KERNEL_AVX512; ++k) {
        fc_hdr_options probe;
        fc_hdr_options_default(&probe);
        probe.kernel = (fc_hdr_kernel)k;
        if (fc_hdr_merge(&s->cal, f, FRAMES, &probe, irr, NULL, W, NULL, NULL, 0) == FC_OK) {
            kernels[n_kernels++] = (fc_hdr_kernel)k;
        } else {
            fprintf(stderr, "no %s kernel on this CPU or build\n", kernel_name((fc_hdr_kernel)k));
        }
    }
    for (int k = 0; k < n_kernels; ++k) {
        g_kernel = kernels[k];
        test_residuals(s, irr, var);
        test_threads_identical(s, irr);
        against_references(s, irr, var, &ref);
        test_saturated_no_leak(s, irr, var);
        test_underexposed(s);
    }
    g_refinements = 3; /* the running estimates between refinements */
    for (int k = 0; k < n_kernels; ++k) {
        g_kernel = kernels[k];
        test_residuals(s, irr, var);
        against_references(s, irr, var, &ref);
    }
    g_refinements = 1;
    for (int k = 0; k < n_kernels; ++k) {
        g_kernel = kernels[k];
        test_equal_exposures_kept();
    }
    for (int k = 0; k < n_kernels; ++k) { /* last: it marks a defect and saturates a pixel */
        g_kernel = kernels[k];
        test_defects_and_all_saturated(s);
    }
    test_bad_input(s);
    fc_calibration_free(&s->cal);
    free(s);
    free(irr);
    free(ref.irr_portable);
    free(ref.irr_avx2);
    free(ref.var_avx2);
    free(var);
    TEST_DONE();
}
