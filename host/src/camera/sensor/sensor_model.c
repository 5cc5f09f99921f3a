/* The image-sensor model (equations in filtercam/sensor_model.h and docs/camera.md §Sensor model).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "filtercam/sensor_model.h"

#define PLANCK      6.62607015e-34 /* J·s */
#define LIGHT_SPEED 299792458.0    /* m/s */

/* Marsaglia & Tsang's ziggurat for N(0, 1) ("The Ziggurat Method for Generating Random Variables", 2000), 128
 * layers; the layer index and the 32-bit abscissa come from disjoint bits of one 64-bit draw. */
typedef struct ziggurat {
    uint32_t k[128];
    double w[128], f[128];
} ziggurat;

struct fc_sensor {
    fc_sensor_model m;
    ziggurat zig;
    size_t n;
    double *response; /* QE-relative response 1 + PRNU (0: dead) */
    double *dark;     /* e⁻/s */
    uint8_t *defect;
};

fc_result fc_sensor_model_default(fc_sensor_model *m)
{
    if (!m) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *m = (fc_sensor_model){.width = 1456,
                           .height = 1088,
                           .pitch_x_mm = 3.45e-3,
                           .pitch_y_mm = 3.45e-3,
                           .wavelength_nm = 550.0,
                           .quantum_efficiency = 0.6,
                           .full_well_e = 10000.0,
                           .conversion_dn_per_e = 0.4,
                           .read_noise_e = 2.2,
                           .dark_current_e_s = 5.0,
                           .prnu = 0.01,
                           .dsnu = 0.2,
                           .black_level_dn = 60.0,
                           .adc_bits = 12,
                           .gamma = 1.0,
                           .hot_fraction = 1e-5,
                           .hot_dark_e_s = 2e4,
                           .dead_fraction = 1e-5,
                           .seed = 1,
                           .threads = 1};
    return FC_OK;
}

static fc_result bad(char *err, size_t errlen, const char *field, const char *rule)
{
    if (err && errlen) {
        snprintf(err, errlen, "sensor model: %s must be %s", field, rule);
    }
    return FC_ERR_INVALID_ARGUMENT;
}

fc_result fc_sensor_model_validate(const fc_sensor_model *m, char *err, size_t errlen)
{
    if (!m) {
        return FC_ERR_NULL_ARGUMENT;
    }
#define POSITIVE(f)                                                                                                    \
    if (!(isfinite(m->f) && m->f > 0))                                                                                 \
    return bad(err, errlen, #f, "a positive number")
#define NONNEG(f)                                                                                                      \
    if (!(isfinite(m->f) && m->f >= 0))                                                                                \
    return bad(err, errlen, #f, "a number >= 0")
    if (m->width < 1 || m->height < 1 || (int64_t)m->width * m->height > (int64_t)1 << 28) {
        return bad(err, errlen, "width x height", "at least 1 x 1 and at most 2^28 pixels");
    }
    POSITIVE(pitch_x_mm);
    POSITIVE(pitch_y_mm);
    POSITIVE(wavelength_nm);
    POSITIVE(full_well_e);
    POSITIVE(conversion_dn_per_e);
    POSITIVE(gamma);
    NONNEG(read_noise_e);
    NONNEG(dark_current_e_s);
    NONNEG(prnu);
    NONNEG(dsnu);
    NONNEG(black_level_dn);
    NONNEG(hot_dark_e_s);
#undef POSITIVE
#undef NONNEG
    if (!(m->quantum_efficiency > 0 && m->quantum_efficiency <= 1)) {
        return bad(err, errlen, "quantum_efficiency", "in (0, 1]");
    }
    if (m->adc_bits < 8 || m->adc_bits > 16) {
        return bad(err, errlen, "adc_bits", "8..16");
    }
    if (!(m->black_level_dn < (double)((1u << m->adc_bits) - 1u))) {
        return bad(err, errlen, "black_level_dn", "below the ADC's largest value");
    }
    if (!(m->hot_fraction >= 0 && m->hot_fraction < 1)) {
        return bad(err, errlen, "hot_fraction", "in [0, 1)");
    }
    if (!(m->dead_fraction >= 0 && m->dead_fraction < 1)) {
        return bad(err, errlen, "dead_fraction", "in [0, 1)");
    }
    if (m->threads < 1 || m->threads > 256) {
        return bad(err, errlen, "threads", "1..256");
    }
    return FC_OK;
}

/* ---- counter-based random numbers: every (seed, stream, pixel) has its own sequence */

typedef struct rng {
    uint64_t s;
} rng;

static uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static rng rng_for(uint64_t seed, uint64_t stream, uint64_t pixel)
{
    rng r = {mix64(mix64(seed ^ 0x9e3779b97f4a7c15ull) ^ mix64(stream + 0x632be59bd9b4e019ull) ^ pixel)};
    return r;
}

/* splitmix64 step. */
static uint64_t next_u64(rng *r)
{
    r->s += 0x9e3779b97f4a7c15ull;
    return mix64(r->s);
}

/* Uniform in (0, 1). */
static double uniform(rng *r)
{
    return ((double)(next_u64(r) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

#define ZIG_R 3.442619855899
#define ZIG_V 9.91256303526217e-3

static void ziggurat_init(ziggurat *z)
{
    const double m1 = 2147483648.0;
    double dn = ZIG_R, tn = dn;
    const double q = ZIG_V / exp(-0.5 * dn * dn);
    z->k[0] = (uint32_t)((dn / q) * m1);
    z->k[1] = 0;
    z->w[0] = q / m1;
    z->w[127] = dn / m1;
    z->f[0] = 1.0;
    z->f[127] = exp(-0.5 * dn * dn);
    for (int i = 126; i >= 1; i--) {
        dn = sqrt(-2.0 * log(ZIG_V / dn + exp(-0.5 * dn * dn)));
        z->k[i + 1] = (uint32_t)((dn / tn) * m1);
        tn = dn;
        z->f[i] = exp(-0.5 * dn * dn);
        z->w[i] = dn / m1;
    }
}

static double normal(const ziggurat *z, rng *r)
{
    for (;;) {
        const uint64_t u = next_u64(r);
        const int32_t hz = (int32_t)(uint32_t)(u >> 32);
        const uint32_t iz = (uint32_t)u & 127u;
        const uint32_t mag = hz < 0 ? (uint32_t)(-(int64_t)hz) : (uint32_t)hz;
        const double x = hz * z->w[iz];
        if (mag < z->k[iz]) {
            return x; /* inside the layer's rectangle: ~99 % of draws */
        }
        if (iz == 0) {
            /* The tail beyond R, by Marsaglia's exponential method. */
            double xt, yt;
            do {
                xt = -log(uniform(r)) / ZIG_R;
                yt = -log(uniform(r));
            } while (yt + yt < xt * xt);
            return hz > 0 ? ZIG_R + xt : -ZIG_R - xt;
        }
        if (z->f[iz] + uniform(r) * (z->f[iz - 1] - z->f[iz]) < exp(-0.5 * x * x)) {
            return x;
        }
    }
}

/* Poisson(mu): inversion for small mu, Hörmann's transformed rejection (PTRS, 1993) otherwise; both exact. */
static double poisson(rng *r, double mu)
{
    if (mu <= 0) {
        return 0;
    }
    if (mu < 10) {
        double p = exp(-mu), f = p, u = uniform(r);
        double k = 0;
        while (u > f && k < 1000) {
            k += 1;
            p *= mu / k;
            f += p;
        }
        return k;
    }
    const double smu = sqrt(mu), b = 0.931 + 2.53 * smu, a = -0.059 + 0.02483 * b;
    const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4), vr = 0.9277 - 3.6224 / (b - 2.0);
    for (;;) {
        const double u = uniform(r) - 0.5, v = uniform(r);
        const double us = 0.5 - fabs(u);
        const double k = floor((2.0 * a / us + b) * u + mu + 0.43);
        if (us >= 0.07 && v <= vr) {
            return k;
        }
        if (k < 0 || (us < 0.013 && v > us)) {
            continue;
        }
        int sign;
        if (log(v * inv_alpha / (a / (us * us) + b)) <= -mu + k * log(mu) - lgamma_r(k + 1.0, &sign)) {
            return k;
        }
    }
}

/* Stream ids: patterns and the temporal noise of frame f (stream 16 + f). */
enum { STREAM_PRNU = 1, STREAM_DSNU = 2, STREAM_DEFECT = 3, STREAM_FRAME0 = 16 };

fc_result fc_sensor_create(const fc_sensor_model *m, fc_sensor **out, char *err, size_t errlen)
{
    if (!m || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    fc_result rc = fc_sensor_model_validate(m, err, errlen);
    if (rc != FC_OK) {
        return rc;
    }
    fc_sensor *s = calloc(1, sizeof *s);
    if (!s) {
        return FC_ERR_NO_MEMORY;
    }
    s->m = *m;
    ziggurat_init(&s->zig);
    s->n = (size_t)m->width * (size_t)m->height;
    s->response = malloc(s->n * sizeof *s->response);
    s->dark = malloc(s->n * sizeof *s->dark);
    s->defect = malloc(s->n);
    if (!s->response || !s->dark || !s->defect) {
        fc_sensor_destroy(s);
        return FC_ERR_NO_MEMORY;
    }
    for (size_t i = 0; i < s->n; i++) {
        rng rp = rng_for(m->seed, STREAM_PRNU, i), rd = rng_for(m->seed, STREAM_DSNU, i);
        rng rx = rng_for(m->seed, STREAM_DEFECT, i);
        const double u = uniform(&rx);
        s->defect[i] = u < m->dead_fraction                     ? FC_PIXEL_DEAD
                       : u < m->dead_fraction + m->hot_fraction ? FC_PIXEL_HOT
                                                                : FC_PIXEL_OK;
        s->response[i] = s->defect[i] == FC_PIXEL_DEAD ? 0.0 : fmax(0.0, 1.0 + m->prnu * normal(&s->zig, &rp));
        s->dark[i] = s->defect[i] == FC_PIXEL_HOT
                         ? m->hot_dark_e_s
                         : m->dark_current_e_s * fmax(0.0, 1.0 + m->dsnu * normal(&s->zig, &rd));
    }
    *out = s;
    return FC_OK;
}

void fc_sensor_destroy(fc_sensor *s)
{
    if (!s) {
        return;
    }
    free(s->response);
    free(s->dark);
    free(s->defect);
    free(s);
}

const fc_sensor_model *fc_sensor_get_model(const fc_sensor *s)
{
    return s ? &s->m : NULL;
}

const double *fc_sensor_response_map(const fc_sensor *s)
{
    return s ? s->response : NULL;
}

const double *fc_sensor_dark_map(const fc_sensor *s)
{
    return s ? s->dark : NULL;
}

const uint8_t *fc_sensor_defect_map(const fc_sensor *s)
{
    return s ? s->defect : NULL;
}

typedef struct expose_job {
    const fc_sensor *s;
    const double *irradiance;
    double exposure_s, gain;
    uint64_t frame;
    uint16_t *out;
    size_t first, last;
    int bad_input;
} expose_job;

static void *expose_range(void *arg)
{
    expose_job *j = arg;
    const fc_sensor_model *m = &j->s->m;
    /* photons per (W/m²) over the pixel and the exposure: A·t/(h·c/λ) */
    const double area_m2 = m->pitch_x_mm * m->pitch_y_mm * 1e-6;
    const double photons_per_e = area_m2 * j->exposure_s * (m->wavelength_nm * 1e-9) / (PLANCK * LIGHT_SPEED);
    const double k = m->conversion_dn_per_e * j->gain, top = (double)((1u << m->adc_bits) - 1u);
    const double black = m->black_level_dn, range = top - black;
    const int linear = m->gamma == 1.0;
    for (size_t i = j->first; i < j->last; i++) {
        const double e = j->irradiance[i];
        if (!(e >= 0) || !isfinite(e)) {
            j->bad_input = 1;
            return NULL;
        }
        if (j->s->defect[i] == FC_PIXEL_DEAD) {
            j->out[i] = (uint16_t)lround(black);
            continue;
        }
        rng r = rng_for(m->seed, STREAM_FRAME0 + j->frame, i);
        const double mu = m->quantum_efficiency * j->s->response[i] * e * photons_per_e + j->s->dark[i] * j->exposure_s;
        const double shot = poisson(&r, mu);
        const double electrons = shot < m->full_well_e ? shot : m->full_well_e;
        double y = k * (m->read_noise_e > 0 ? electrons + m->read_noise_e * normal(&j->s->zig, &r) : electrons);
        if (!linear && y > 0) {
            y = range * pow(y / range, m->gamma);
        }
        /* Round to the nearest DN (halves up) and clip to the ADC's range. */
        const double v = black + y + 0.5;
        j->out[i] = (uint16_t)(v < 1.0 ? 0.0 : v >= top + 1.0 ? top : v);
    }
    return NULL;
}

fc_result fc_sensor_expose(const fc_sensor *s, const double *irradiance, size_t len, double exposure_us, double gain,
                           uint64_t frame_index, uint16_t *out, size_t out_len)
{
    if (!s || !irradiance || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (len < s->n || out_len < s->n) {
        return FC_ERR_CAPACITY;
    }
    if (!(isfinite(exposure_us) && exposure_us > 0) || !(isfinite(gain) && gain > 0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const size_t nthreads = (size_t)s->m.threads < s->n ? (size_t)s->m.threads : 1;
    expose_job jobs[256];
    pthread_t tid[256];
    size_t started = 0;
    for (size_t t = 0; t < nthreads; t++) {
        jobs[t] = (expose_job){.s = s,
                               .irradiance = irradiance,
                               .exposure_s = exposure_us * 1e-6,
                               .gain = gain,
                               .frame = frame_index,
                               .out = out,
                               .first = s->n * t / nthreads,
                               .last = s->n * (t + 1) / nthreads};
    }
    for (size_t t = 1; t < nthreads; t++) {
        if (pthread_create(&tid[t], NULL, expose_range, &jobs[t]) != 0) {
            break;
        }
        started = t;
    }
    expose_range(&jobs[0]);
    for (size_t t = 1; t <= started; t++) {
        pthread_join(tid[t], NULL);
    }
    /* Ranges whose thread could not start run here. */
    for (size_t t = started + 1; t < nthreads; t++) {
        expose_range(&jobs[t]);
    }
    for (size_t t = 0; t < nthreads; t++) {
        if (jobs[t].bad_input) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    return FC_OK;
}

double fc_sensor_electrons_per_wm2(const fc_sensor_model *m)
{
    return m->quantum_efficiency * m->pitch_x_mm * m->pitch_y_mm * 1e-6 * m->wavelength_nm * 1e-9 /
           (PLANCK * LIGHT_SPEED);
}

fc_result fc_sensor_calibration(const fc_sensor *s, double gain, fc_calibration *cal)
{
    if (!s || !cal) {
        return FC_ERR_NULL_ARGUMENT;
    }
    const fc_sensor_model *m = &s->m;
    if (m->gamma != 1.0 || !(gain > 0)) {
        return m->gamma != 1.0 ? FC_ERR_UNSUPPORTED : FC_ERR_INVALID_ARGUMENT;
    }
    fc_result rc = fc_calibration_init(cal, (uint32_t)m->width, (uint32_t)m->height, m->black_level_dn);
    if (rc != FC_OK) {
        return rc;
    }
    cal->gain = m->conversion_dn_per_e * gain;
    cal->read_noise = sqrt(pow(cal->gain * m->read_noise_e, 2) + 1.0 / 12.0);
    cal->saturation = m->black_level_dn + cal->gain * m->full_well_e - 4.0 * cal->read_noise;
    for (size_t j = 0; j < s->n; ++j) {
        cal->dark_rate[j] = (float)(cal->gain * s->dark[j]);
        cal->flat[j] = s->defect[j] ? 1.0f : (float)s->response[j];
        cal->defect[j] = s->defect[j] == FC_PIXEL_HOT    ? FC_DEFECT_HOT
                         : s->defect[j] == FC_PIXEL_DEAD ? FC_DEFECT_DEAD
                                                         : 0;
    }
    return FC_OK;
}
