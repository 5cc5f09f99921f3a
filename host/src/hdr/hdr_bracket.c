/* The automatic exposure bracket (docs/hdr.md §3): plan from a predicted irradiance range, predict the next
 * position's range from the last merge, extend a bracket that left pixels saturated or underexposed.
 * SPDX-License-Identifier: MIT */
#include "filtercam/hdr.h"

#include <math.h>
#include <string.h>

/* Quantiles from a histogram of log10 irradiance: 64 bins per decade over 1e-6 .. 1e14 e-/s (3.7 % per bin). */
#define HIST_DECADE_LO  (-6)
#define HIST_DECADES    20
#define HIST_PER_DECADE 64
#define HIST_BINS       (HIST_DECADES * HIST_PER_DECADE)

void fc_bracket_config_default(fc_bracket_config *cfg)
{
    if (!cfg) {
        return;
    }
    *cfg = (fc_bracket_config){.exposure_min_s = 1e-5,
                               .exposure_max_s = 10.0,
                               .max_frames = 8,
                               .low = 0.02,
                               .high = 0.8,
                               .background = 0.0,
                               .margin = 2.0};
}

static int config_valid(const fc_bracket_config *cfg)
{
    return cfg->exposure_min_s > 0 && cfg->exposure_max_s >= cfg->exposure_min_s && isfinite(cfg->exposure_max_s) &&
           cfg->max_frames >= 1 && cfg->max_frames <= FC_HDR_MAX_FRAMES && cfg->low > 0 && cfg->high > cfg->low &&
           cfg->high < 1 && cfg->background >= 0 && cfg->margin >= 1 && isfinite(cfg->margin);
}

/* Mean black level over good pixels: the bracket plans on the sensor's typical signal range. */
static double mean_black(const fc_calibration *cal)
{
    const size_t n = (size_t)cal->width * cal->height;
    double sum = 0;
    size_t good = 0;
    for (size_t j = 0; j < n; ++j) {
        if (cal->defect[j]) {
            continue;
        }
        sum += cal->black[j];
        good++;
    }
    return good ? sum / (double)good : cal->black[0];
}

static double clamp(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

fc_result fc_bracket_plan(const fc_calibration *cal, const fc_bracket_config *cfg, double phi_lo, double phi_hi,
                          double *times, uint32_t *n, int *covered)
{
    if (!cal || !cfg || !times || !n || !covered) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_calibration_check(cal, NULL, 0);
    if (r != FC_OK) {
        return r;
    }
    if (!config_valid(cfg) || !(phi_lo > 0) || !(phi_hi >= phi_lo) || !isfinite(phi_hi)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double range = cal->saturation - mean_black(cal);
    if (!(range > 0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    /* Shortest: the brightest pixel's signal g·Φ·t at `high`; longest: the darkest at `low`. */
    double t_short = cfg->high * range / (cal->gain * phi_hi);
    double t_long = cfg->low * range / (cal->gain * phi_lo);
    *covered = t_short >= cfg->exposure_min_s && t_long <= cfg->exposure_max_s;
    t_short = clamp(t_short, cfg->exposure_min_s, cfg->exposure_max_s);
    t_long = clamp(t_long, cfg->exposure_min_s, cfg->exposure_max_s);
    if (t_long <= t_short) { /* one frame exposes the whole range; the longest that saturates nothing */
        times[0] = t_short;
        *n = 1;
        return FC_OK;
    }
    const double ratio = cfg->high / cfg->low;
    uint32_t frames = (uint32_t)ceil(log(t_long / t_short) / log(ratio) - 1e-9) + 1;
    if (frames > cfg->max_frames) {
        frames = cfg->max_frames;
        *covered = 0;
    }
    if (frames == 1) {
        times[0] = t_short;
    } else {
        for (uint32_t i = 0; i < frames; ++i) {
            times[i] = t_short * pow(t_long / t_short, (double)i / (double)(frames - 1));
        }
    }
    *n = frames;
    return FC_OK;
}

fc_result fc_bracket_predict(const fc_bracket_config *cfg, const float *irradiance, uint32_t width, uint32_t height,
                             size_t stride, double q, double *phi_lo, double *phi_hi)
{
    if (!cfg || !irradiance || !phi_lo || !phi_hi) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!config_valid(cfg) || width == 0 || height == 0 || stride < width || !(q >= 0 && q < 0.5)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    static const double lowest = 1e-6; /* e-/s: a pixel at or below zero counts as this dim */
    uint64_t hist[HIST_BINS];
    memset(hist, 0, sizeof hist);
    uint64_t count = 0;
    for (uint32_t y = 0; y < height; ++y) {
        const float *row = irradiance + (size_t)y * stride;
        for (uint32_t x = 0; x < width; ++x) {
            const double v = row[x];
            if (!isfinite(v)) {
                continue;
            }
            const double l = (log10(fmax(v, lowest)) - HIST_DECADE_LO) * HIST_PER_DECADE;
            hist[(int)clamp(l, 0, HIST_BINS - 1)]++;
            count++;
        }
    }
    if (count == 0) {
        return FC_ERR_NO_SOLUTION;
    }
    const uint64_t lo_rank = (uint64_t)(q * (double)count), hi_rank = count - 1 - lo_rank;
    uint64_t seen = 0;
    int lo_bin = -1, hi_bin = HIST_BINS - 1;
    for (int b = 0; b < HIST_BINS; ++b) {
        seen += hist[b];
        if (lo_bin < 0 && seen > lo_rank) {
            lo_bin = b;
        }
        if (seen > hi_rank) {
            hi_bin = b;
            break;
        }
    }
    /* Bin edges outward: the low end of the low bin, the high end of the high bin. */
    const double lo = pow(10.0, HIST_DECADE_LO + (double)lo_bin / HIST_PER_DECADE);
    const double hi = pow(10.0, HIST_DECADE_LO + (double)(hi_bin + 1) / HIST_PER_DECADE);
    *phi_lo = fmax(lo, cfg->background) / cfg->margin;
    *phi_hi = fmax(hi, *phi_lo) * cfg->margin;
    return FC_OK;
}

fc_result fc_bracket_extend(const fc_bracket_config *cfg, const double *times, uint32_t n, const fc_hdr_stats *stats,
                            double *time, int *add)
{
    if (!cfg || !times || !stats || !time || !add) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!config_valid(cfg) || n == 0) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *add = 0;
    if (n >= cfg->max_frames) {
        return FC_OK;
    }
    double shortest = times[0], longest = times[0];
    for (uint32_t i = 1; i < n; ++i) {
        shortest = fmin(shortest, times[i]);
        longest = fmax(longest, times[i]);
    }
    const double ratio = cfg->high / cfg->low;
    if (stats->saturated > 0 && shortest > cfg->exposure_min_s) {
        *time = fmax(shortest / ratio, cfg->exposure_min_s);
        *add = 1;
    } else if (stats->underexposed > 0 && longest < cfg->exposure_max_s) {
        *time = fmin(longest * ratio, cfg->exposure_max_s);
        *add = 1;
    }
    return FC_OK;
}
