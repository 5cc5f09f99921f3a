/* The C tests' own seeded sensor model (calib.h's noise model, sampled): a splitmix64 generator, Gaussian
 * (Box–Muller) and Poisson samples (inversion below a mean of 64, else the rounded normal N(λ, λ), whose first two
 * moments are the Poisson's — what the merge's estimator and its variance depend on), and one raw frame.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_COMMON_SENSOR_MODEL_H
#define FILTERCAM_TESTS_COMMON_SENSOR_MODEL_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

static inline uint64_t sm_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static inline double sm_unit(uint64_t *s)
{
    return (double)(sm_next(s) >> 11) * 0x1.0p-53;
}

static inline double sm_gauss(uint64_t *s)
{
    const double u = sm_unit(s), v = sm_unit(s);
    return sqrt(-2.0 * log(1.0 - u)) * cos(6.283185307179586 * v);
}

static inline double sm_poisson(uint64_t *s, double lambda)
{
    if (lambda <= 0) {
        return 0;
    }
    if (lambda >= 64) {
        const double k = floor(lambda + sqrt(lambda) * sm_gauss(s) + 0.5);
        return k < 0 ? 0 : k;
    }
    const double u = sm_unit(s);
    double p = exp(-lambda), cdf = p;
    double k = 0;
    while (u > cdf && k < 1000) {
        k += 1;
        p *= lambda / k;
        cdf += p;
    }
    return k;
}

/** A sensor: truth of every calib.h parameter, per pixel where the model has a map. */
typedef struct sm_sensor {
    uint32_t width, height;
    double gain, read_noise, full_well; /* DN/e-, DN, e- */
    const float *black, *dark_e, *flat; /* DN, e-/s, relative response */
    const uint8_t *stuck;               /* non-NULL: pixel reads stuck_value whatever the light (a dead pixel) */
    uint16_t stuck_value;
    const uint8_t *noisy; /* non-NULL: these pixels add noisy_sigma DN of temporal noise (RTS-like) */
    double noisy_sigma;
} sm_sensor;

/** One raw frame of irradiance phi (e-/s, row-major) exposed for t seconds. */
static inline void sm_frame(const sm_sensor *sn, const float *phi, double t, uint64_t *seed, uint16_t *out)
{
    const size_t n = (size_t)sn->width * sn->height;
    for (size_t j = 0; j < n; ++j) {
        if (sn->stuck && sn->stuck[j]) {
            out[j] = sn->stuck_value;
            continue;
        }
        double e = sm_poisson(seed, (sn->flat ? sn->flat[j] : 1.0) * phi[j] * t) +
                   sm_poisson(seed, (sn->dark_e ? sn->dark_e[j] : 0.0) * t);
        if (e > sn->full_well) {
            e = sn->full_well;
        }
        const double extra = sn->noisy && sn->noisy[j] ? sn->noisy_sigma * sm_gauss(seed) : 0.0;
        const double v = floor(sn->black[j] + sn->gain * e + sn->read_noise * sm_gauss(seed) + extra + 0.5);
        out[j] = (uint16_t)(v < 0 ? 0 : v > 65535 ? 65535 : v);
    }
}

#endif
