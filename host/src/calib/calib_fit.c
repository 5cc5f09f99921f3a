/* Fitting a calibration from frames (docs/hdr.md §5): black and dark current per pixel from dark frames, read
 * noise, hot and noisy pixels; flat field, dead pixels, photon-transfer gain and linearity from flat frames; the
 * saturation level from an overexposed frame. Accumulation is per row, in double, so memory stays O(width).
 * SPDX-License-Identifier: MIT */
#include "filtercam/calib.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "errmsg.h"

/* Robust statistics use at most this many pixels, taken on a regular grid. */
#define ROBUST_SAMPLES   65536
/* Temporal-noise outliers are classified only with this many frames at one exposure (χ² with ≥ 7 dof). */
#define NOISY_MIN_FRAMES 8
#define NOISY_FACTOR     8.0 /* χ²₇/7 > 8: a false alarm in fewer than 1e-8 of normal pixels */

static int cmp_float(const void *a, const void *b)
{
    const float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Median and robust σ (1.4826·MAD) of a map over good pixels, from a regular subsample. */
static fc_result robust_stats(const fc_calibration *cal, const float *map, double *median, double *sigma)
{
    const size_t n = (size_t)cal->width * cal->height;
    const size_t step = n > ROBUST_SAMPLES ? n / ROBUST_SAMPLES : 1;
    float *s = malloc((n / step + 1) * sizeof *s);
    if (!s) {
        return FC_ERR_NO_MEMORY;
    }
    size_t m = 0;
    for (size_t j = 0; j < n; j += step) {
        if (!cal->defect[j]) {
            s[m++] = map[j];
        }
    }
    if (m == 0) {
        free(s);
        return FC_ERR_NO_SOLUTION;
    }
    qsort(s, m, sizeof *s, cmp_float);
    *median = s[m / 2];
    for (size_t i = 0; i < m; ++i) {
        s[i] = fabsf(s[i] - (float)*median);
    }
    qsort(s, m, sizeof *s, cmp_float);
    *sigma = 1.4826 * s[m / 2];
    free(s);
    return FC_OK;
}

static fc_result check_frames(const fc_calibration *cal, const fc_calib_frame *frames, uint32_t count, char *err,
                              size_t errlen)
{
    fc_result r = fc_calibration_check(cal, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    if (!frames || count == 0) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "no calibration frames given");
    }
    for (uint32_t i = 0; i < count; ++i) {
        if (!frames[i].data) {
            return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "calibration frame %u has no data", i);
        }
        if (frames[i].stride < cal->width) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "calibration frame %u: stride %zu < width %u", i,
                           frames[i].stride, cal->width);
        }
        if (!(frames[i].exposure_s > 0) || !isfinite(frames[i].exposure_s)) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "calibration frame %u: exposure %g s must be > 0", i,
                           frames[i].exposure_s);
        }
    }
    return FC_OK;
}

static double shortest_exposure(const fc_calib_frame *frames, uint32_t count)
{
    double t = frames[0].exposure_s;
    for (uint32_t i = 1; i < count; ++i) {
        t = fmin(t, frames[i].exposure_s);
    }
    return t;
}

/* Per-pixel temporal variance at the shortest exposure → read noise (mean over pixels) and noisy pixels. */
static fc_result fit_read_noise(fc_calibration *cal, const fc_calib_frame *frames, uint32_t count, double t0)
{
    uint32_t m = 0;
    for (uint32_t i = 0; i < count; ++i) {
        m += frames[i].exposure_s == t0;
    }
    if (m < 2) {
        return FC_OK; /* no repeated frame: the read noise stays as given */
    }
    double *sum = malloc(cal->width * sizeof *sum), *sum2 = malloc(cal->width * sizeof *sum2);
    float *var = malloc((size_t)cal->width * cal->height * sizeof *var);
    if (!sum || !sum2 || !var) {
        free(sum);
        free(sum2);
        free(var);
        return FC_ERR_NO_MEMORY;
    }
    double total = 0;
    size_t good = 0;
    for (uint32_t y = 0; y < cal->height; ++y) {
        memset(sum, 0, cal->width * sizeof *sum);
        memset(sum2, 0, cal->width * sizeof *sum2);
        for (uint32_t i = 0; i < count; ++i) {
            if (frames[i].exposure_s != t0) {
                continue;
            }
            const uint16_t *v = frames[i].data + (size_t)y * frames[i].stride;
            for (uint32_t x = 0; x < cal->width; ++x) {
                sum[x] += v[x];
                sum2[x] += (double)v[x] * v[x];
            }
        }
        for (uint32_t x = 0; x < cal->width; ++x) {
            const size_t j = (size_t)y * cal->width + x;
            const double s2 = (sum2[x] - sum[x] * sum[x] / m) / (m - 1);
            var[j] = (float)s2;
            if (cal->defect[j]) {
                continue;
            }
            total += s2;
            good++;
        }
    }
    fc_result r = FC_OK;
    if (good == 0) {
        r = FC_ERR_NO_SOLUTION;
    } else {
        /* The mean with the noisy tail trimmed (a pixel far above the typical noise does not set the read noise). */
        double median, sigma;
        r = robust_stats(cal, var, &median, &sigma);
        if (r == FC_OK) {
            total = 0;
            good = 0;
            const size_t n = (size_t)cal->width * cal->height;
            for (size_t j = 0; j < n; ++j) {
                if (cal->defect[j] || var[j] > 10.0 * median + 1.0) {
                    continue;
                }
                total += var[j];
                good++;
            }
            const double r2 = good ? total / (double)good : median;
            cal->read_noise = sqrt(r2);
            if (m >= NOISY_MIN_FRAMES) {
                for (size_t j = 0; j < n; ++j) {
                    if (var[j] > NOISY_FACTOR * r2 + 1.0) {
                        cal->defect[j] |= FC_DEFECT_NOISY;
                    }
                }
            }
        }
    }
    free(sum);
    free(sum2);
    free(var);
    return r;
}

fc_result fc_calibration_fit_dark(fc_calibration *cal, const fc_calib_frame *frames, uint32_t count, double hot_sigmas,
                                  char *err, size_t errlen)
{
    fc_result r = check_frames(cal, frames, count, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    if (!(hot_sigmas > 0)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "hot_sigmas must be > 0");
    }
    double t_mean = 0;
    for (uint32_t i = 0; i < count; ++i) {
        t_mean += frames[i].exposure_s / count;
    }
    double s_tt = 0;
    for (uint32_t i = 0; i < count; ++i) {
        s_tt += (frames[i].exposure_s - t_mean) * (frames[i].exposure_s - t_mean);
    }
    if (!(s_tt > 1e-12 * t_mean * t_mean)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                       "dark frames need at least two distinct exposure times to separate black and dark current");
    }
    double *sv = malloc(cal->width * sizeof *sv), *stv = malloc(cal->width * sizeof *stv);
    if (!sv || !stv) {
        free(sv);
        free(stv);
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for the dark fit");
    }
    /* Least squares per pixel: d = Σ(t − t̄)·v / Σ(t − t̄)², b = v̄ − d·t̄. */
    for (uint32_t y = 0; y < cal->height; ++y) {
        memset(sv, 0, cal->width * sizeof *sv);
        memset(stv, 0, cal->width * sizeof *stv);
        for (uint32_t i = 0; i < count; ++i) {
            const uint16_t *v = frames[i].data + (size_t)y * frames[i].stride;
            const double dt = frames[i].exposure_s - t_mean;
            for (uint32_t x = 0; x < cal->width; ++x) {
                sv[x] += v[x];
                stv[x] += dt * v[x];
            }
        }
        for (uint32_t x = 0; x < cal->width; ++x) {
            const size_t j = (size_t)y * cal->width + x;
            const double d = stv[x] / s_tt;
            cal->dark_rate[j] = (float)d;
            cal->black[j] = (float)(sv[x] / count - d * t_mean);
        }
    }
    free(sv);
    free(stv);

    double med_d, sig_d, med_b, sig_b;
    if (robust_stats(cal, cal->dark_rate, &med_d, &sig_d) != FC_OK ||
        robust_stats(cal, cal->black, &med_b, &sig_b) != FC_OK) {
        return fc_fail(err, errlen, FC_ERR_NO_SOLUTION, "no good pixel (or no memory) for the hot-pixel statistics");
    }
    const size_t n = (size_t)cal->width * cal->height;
    for (size_t j = 0; j < n; ++j) {
        if (cal->dark_rate[j] > med_d + hot_sigmas * sig_d + 1e-9 || cal->black[j] > med_b + hot_sigmas * sig_b + 0.5) {
            cal->defect[j] |= FC_DEFECT_HOT;
        }
    }
    r = fit_read_noise(cal, frames, count, shortest_exposure(frames, count));
    return r == FC_OK ? FC_OK : fc_fail(err, errlen, r, "read-noise fit failed: %s", fc_result_message(r));
}

/* One exposure level of the flat series: the dark-corrected mean per pixel over its frames (into m), the mean over
 * good pixels, whether any good sample saturated, and the temporal variance of the first pair's difference. */
typedef struct flat_level {
    double t, signal, raw_signal, pair_var;
    uint32_t frames;
    int saturated;
} flat_level;

static void analyse_level(const fc_calibration *cal, const fc_calib_frame *frames, uint32_t count, double t, float *m,
                          flat_level *lv)
{
    *lv = (flat_level){.t = t};
    const uint16_t *first = NULL, *second = NULL;
    size_t s1 = 0, s2 = 0;
    for (uint32_t i = 0; i < count; ++i) {
        if (frames[i].exposure_s != t) {
            continue;
        }
        if (!first) {
            first = frames[i].data;
            s1 = frames[i].stride;
        } else if (!second) {
            second = frames[i].data;
            s2 = frames[i].stride;
        }
        lv->frames++;
    }
    const float sat = (float)cal->saturation;
    double sum = 0, sum_raw = 0, dsum = 0, dsum2 = 0;
    size_t good = 0;
    for (uint32_t y = 0; y < cal->height; ++y) {
        for (uint32_t x = 0; x < cal->width; ++x) {
            const size_t j = (size_t)y * cal->width + x;
            double acc = 0;
            for (uint32_t i = 0; i < count; ++i) {
                if (frames[i].exposure_s != t) {
                    continue;
                }
                const uint16_t v = frames[i].data[(size_t)y * frames[i].stride + x];
                if (!cal->defect[j] && (float)v >= sat) {
                    lv->saturated = 1;
                }
                acc += v;
            }
            acc /= lv->frames;
            m[j] = (float)(acc - cal->black[j] - cal->dark_rate[j] * t);
            if (cal->defect[j]) {
                continue;
            }
            sum += m[j];
            sum_raw += acc - cal->black[j];
            good++;
            if (second) {
                const double diff = (double)first[(size_t)y * s1 + x] - second[(size_t)y * s2 + x];
                dsum += diff;
                dsum2 += diff * diff;
            }
        }
    }
    lv->signal = good ? sum / (double)good : 0;
    lv->raw_signal = good ? sum_raw / (double)good : 0;
    if (second && good > 1) {
        lv->pair_var = (dsum2 - dsum * dsum / (double)good) / (double)(good - 1) / 2.0;
    }
}

fc_result fc_calibration_fit_flat(fc_calibration *cal, const fc_calib_frame *frames, uint32_t count,
                                  double dead_tolerance, fc_linearity *lin, char *err, size_t errlen)
{
    fc_result r = check_frames(cal, frames, count, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    if (!(dead_tolerance > 0 && dead_tolerance < 1)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "dead_tolerance must be in (0, 1)");
    }
    const size_t n = (size_t)cal->width * cal->height;
    float *m = malloc(n * sizeof *m), *best = malloc(n * sizeof *best);
    flat_level *levels = malloc(count * sizeof *levels);
    if (!m || !best || !levels) {
        free(m);
        free(best);
        free(levels);
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for the flat fit");
    }
    uint32_t nl = 0;
    double best_signal = -1;
    for (uint32_t i = 0; i < count; ++i) {
        int seen = 0;
        for (uint32_t k = 0; k < nl; ++k) {
            seen |= levels[k].t == frames[i].exposure_s;
        }
        if (seen) {
            continue;
        }
        analyse_level(cal, frames, count, frames[i].exposure_s, m, &levels[nl]);
        if (!levels[nl].saturated && levels[nl].signal > best_signal) {
            best_signal = levels[nl].signal;
            memcpy(best, m, n * sizeof *m);
        }
        nl++;
    }
    if (!(best_signal > 0)) {
        r = fc_fail(err, errlen, FC_ERR_NO_SOLUTION,
                    "no flat level is both lit and unsaturated: shorten the exposure or dim the source");
        goto done;
    }
    /* a_j = m_j / mean, dead pixels marked, then the mean over the remaining good pixels set to exactly 1. */
    double sum = 0;
    size_t good = 0;
    for (size_t j = 0; j < n; ++j) {
        cal->flat[j] = (float)(best[j] / best_signal);
        if (cal->flat[j] < 1 - dead_tolerance || cal->flat[j] > 1 + dead_tolerance) {
            cal->defect[j] |= FC_DEFECT_DEAD;
        }
        if (cal->defect[j]) {
            continue;
        }
        sum += cal->flat[j];
        good++;
    }
    for (size_t j = 0; j < n; ++j) {
        cal->flat[j] = cal->defect[j] ? 1.0f : (float)(cal->flat[j] * (double)good / sum);
    }

    /* Linearity: signal against t through the origin; gain: pair variance = g·signal + σ_R² (photon transfer). */
    double stt = 0, sst = 0, sgs = 0, sgg = 0;
    uint32_t used = 0;
    for (uint32_t k = 0; k < nl; ++k) {
        if (levels[k].saturated) {
            continue;
        }
        sst += levels[k].signal * levels[k].t;
        stt += levels[k].t * levels[k].t;
        if (levels[k].frames >= 2) {
            sgs += (levels[k].pair_var - cal->read_noise * cal->read_noise) * levels[k].raw_signal;
            sgg += levels[k].raw_signal * levels[k].raw_signal;
        }
        used++;
    }
    const double slope = sst / stt;
    double dev = 0;
    for (uint32_t k = 0; k < nl; ++k) {
        if (!levels[k].saturated) {
            dev = fmax(dev, fabs(levels[k].signal - slope * levels[k].t) / (slope * levels[k].t));
        }
    }
    if (sgg > 0) {
        cal->gain = sgs / sgg;
    }
    if (lin) {
        *lin = (fc_linearity){.levels = used, .slope_dn_per_s = slope, .max_rel_deviation = dev, .gain = cal->gain};
    }
done:
    free(m);
    free(best);
    free(levels);
    return r;
}

fc_result fc_calibration_fit_saturation(fc_calibration *cal, const fc_calib_frame *overexposed, double margin_dn,
                                        char *err, size_t errlen)
{
    fc_result r = check_frames(cal, overexposed, 1, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    if (!(margin_dn >= 0)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "margin must be >= 0 DN");
    }
    uint64_t *hist = calloc(65536, sizeof *hist);
    if (!hist) {
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for the saturation histogram");
    }
    uint64_t good = 0;
    for (uint32_t y = 0; y < cal->height; ++y) {
        for (uint32_t x = 0; x < cal->width; ++x) {
            if (cal->defect[(size_t)y * cal->width + x]) {
                continue;
            }
            hist[overexposed->data[(size_t)y * overexposed->stride + x]]++;
            good++;
        }
    }
    /* Dead or weak pixels (below half the median) do not clip: the quantile is taken among the others. */
    uint64_t seen = 0;
    uint32_t median = 0;
    for (; median < 65535 && seen + hist[median] <= good / 2; ++median) {
        seen += hist[median];
    }
    uint64_t responsive = 0;
    for (uint32_t v = median / 2; v < 65536; ++v) {
        responsive += hist[v];
    }
    const uint64_t rank = responsive / 1000;
    seen = 0;
    uint32_t q = median / 2;
    for (; q < 65535; ++q) {
        seen += hist[q];
        if (seen > rank) {
            break;
        }
    }
    free(hist);
    if (good == 0) {
        return fc_fail(err, errlen, FC_ERR_NO_SOLUTION, "no good pixel in the overexposed frame");
    }
    if ((double)q - margin_dn <= cal->black[0]) {
        return fc_fail(err, errlen, FC_ERR_NO_SOLUTION,
                       "the 'overexposed' frame clips at %u DN, not above the black level: is the light on?", q);
    }
    cal->saturation = (double)q - margin_dn;
    return FC_OK;
}
