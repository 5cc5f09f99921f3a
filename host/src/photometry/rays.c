/* Rays importance-sampled from a light field: a sample is picked with probability ∝ max(L, 0)·W_ij (its share
 * of the flux; Walker's alias table, O(1) per ray), its position from φ_P(x)·φ_Q(y), its direction from
 * φ_i(a)·φ_j(b)·cos⁴θ by rejection — an exact draw from the positive part of the interpolant's flux density
 * (docs/photometry.md §5).
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>

#include "filtercam/photometry.h"
#include "optics/parallel.h"
#include "photometry/lf_axis.h"
#include "photometry/lf_internal.h"

#define RAYS_PER_CHUNK 4096 /* the unit of work and of random streams: results do not depend on threads */

typedef struct rng {
    uint64_t s;
} rng;

/* splitmix64: one 64-bit state, full period, passes BigCrush; plenty for Monte-Carlo rays */
static uint64_t rng_next(rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double rng_uniform(rng *r)
{
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}

/* One column of the alias table, packed so that a draw costs one cache line: sample s is kept with probability
 * keep, else `alias` is taken. */
typedef struct alias_entry {
    float keep;
    uint32_t alias;
} alias_entry;

typedef struct ray_job {
    const fc_lf_view *lf;
    const alias_entry *table;
    int64_t n;
    uint64_t count, seed;
    double origin_z;
    float flux;
    float *rays;
} ray_job;

/* The slope of the support of φ_k nearest to 0 (for the rejection bound of cos⁴θ). */
static double nearest_to_zero(int32_t k, int32_t n, double origin, double step)
{
    const double lo = origin + ((double)k - lf_axis_extent_left(k)) * step;
    const double hi = origin + ((double)k + lf_axis_extent_right(k, n)) * step;
    return lo > 0.0 ? lo : (hi < 0.0 ? hi : 0.0);
}

static void ray_chunk(void *ctx, int64_t chunk, int32_t worker)
{
    (void)worker;
    const ray_job *job = ctx;
    const fc_lf_view *lf = job->lf;
    rng r = {job->seed ^ ((uint64_t)chunk * 0xD1B54A32D192ED03ull)};
    const uint64_t first = (uint64_t)chunk * RAYS_PER_CHUNK;
    const uint64_t last = first + RAYS_PER_CHUNK < job->count ? first + RAYS_PER_CHUNK : job->count;
    for (uint64_t k = first; k < last; ++k) {
        const double u = rng_uniform(&r) * (double)job->n;
        int64_t lo = (int64_t)u;
        if (lo >= job->n) {
            lo = job->n - 1;
        }
        if ((float)rng_uniform(&r) >= job->table[lo].keep) {
            lo = job->table[lo].alias;
        }
        const int32_t i = (int32_t)(lo % lf->na), j = (int32_t)((lo / lf->na) % lf->nb);
        const int32_t Q = (int32_t)((lo / ((int64_t)lf->na * lf->nb)) % lf->ny);
        const int32_t P = (int32_t)(lo / ((int64_t)lf->na * lf->nb * lf->ny));
        const double x = lf->x0 + (P + lf_axis_sample(P, lf->nx, rng_uniform(&r), rng_uniform(&r))) * lf->dx;
        const double y = lf->y0 + (Q + lf_axis_sample(Q, lf->ny, rng_uniform(&r), rng_uniform(&r))) * lf->dy;
        const double an = nearest_to_zero(i, lf->na, lf->a0, lf->da), bn = nearest_to_zero(j, lf->nb, lf->b0, lf->db);
        const double bound = lf_cos4(an, bn);
        double a, b;
        do {
            a = lf->a0 + (i + lf_axis_sample(i, lf->na, rng_uniform(&r), rng_uniform(&r))) * lf->da;
            b = lf->b0 + (j + lf_axis_sample(j, lf->nb, rng_uniform(&r), rng_uniform(&r))) * lf->db;
        } while (rng_uniform(&r) * bound > lf_cos4(a, b));
        const double norm = sqrt(1.0 + a * a + b * b);
        float *out = &job->rays[7 * k];
        out[0] = (float)(x - a * job->origin_z);
        out[1] = (float)(y - b * job->origin_z);
        out[2] = (float)job->origin_z;
        out[3] = (float)(a / norm);
        out[4] = (float)(b / norm);
        out[5] = (float)(-1.0 / norm);
        out[6] = job->flux;
    }
}

/* Vose's construction of the alias table of the masses m[0..n) (Σ m = total > 0; m is overwritten). work: 2n
 * scratch indices. */
static void build_alias(double *m, alias_entry *table, int64_t *work, int64_t n, double total)
{
    int64_t *small = work, *large = work + n;
    int64_t ns = 0, nl = 0;
    for (int64_t s = 0; s < n; ++s) {
        m[s] *= (double)n / total;
        table[s].alias = (uint32_t)s;
        if (m[s] < 1.0) {
            small[ns++] = s;
        } else {
            large[nl++] = s;
        }
    }
    while (ns > 0 && nl > 0) {
        const int64_t lo = small[--ns], hi = large[nl - 1];
        table[lo].alias = (uint32_t)hi; /* lo keeps m[lo]; the rest of its column goes to hi */
        m[hi] -= 1.0 - m[lo];
        if (m[hi] < 1.0) {
            --nl;
            small[ns++] = hi;
        }
    }
    while (nl > 0) {
        m[large[--nl]] = 1.0; /* rounding leaves these at 1 ± ε */
    }
    while (ns > 0) {
        m[small[--ns]] = 1.0;
    }
    for (int64_t s = 0; s < n; ++s) {
        table[s].keep = (float)m[s];
    }
}

fc_result fc_lf_sample_rays(const fc_lf_view *lf, uint64_t count, uint64_t seed, double origin_z, int32_t threads,
                            float *rays, double *total_flux, double *negative_flux)
{
    fc_result rc = fc_lf_validate(lf, NULL, 0);
    if (rc != FC_OK) {
        return rc;
    }
    if (!rays || !total_flux) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (count == 0 || threads < 1 || !(isfinite(origin_z) && origin_z >= 0.0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int64_t n = lf_count(lf), ndir = (int64_t)lf->na * lf->nb;
    double *w = malloc((size_t)ndir * sizeof *w);
    double *mass = malloc((size_t)n * sizeof *mass);
    alias_entry *table = n <= (int64_t)UINT32_MAX ? malloc((size_t)n * sizeof *table) : NULL;
    int64_t *work = malloc(2 * (size_t)n * sizeof *work);
    if (!w || !mass || !table || !work) {
        rc = n > (int64_t)UINT32_MAX ? FC_ERR_INVALID_ARGUMENT : FC_ERR_NO_MEMORY;
        goto done;
    }
    rc = lf_direction_weights(lf, w);
    if (rc != FC_OK) {
        goto done;
    }
    double signed_sum = 0.0, negative = 0.0, positive = 0.0;
    for (int64_t s = 0; s < n; ++s) {
        const double m = (double)lf->values[s] * w[s % ndir];
        signed_sum += m;
        if (m < 0.0) {
            negative += m;
        }
        mass[s] = m > 0.0 ? m : 0.0;
        positive += mass[s];
    }
    if (!(positive > 0.0)) {
        rc = FC_ERR_INVALID_ARGUMENT; /* no positive flux to sample */
        goto done;
    }
    build_alias(mass, table, work, n, positive);
    const double area = LF_MM2_TO_M2 * lf->dx * lf->dy;
    *total_flux = area * signed_sum;
    if (negative_flux) {
        *negative_flux = area * negative;
    }
    ray_job job = {.lf = lf,
                   .table = table,
                   .n = n,
                   .count = count,
                   .seed = seed,
                   .origin_z = origin_z,
                   .flux = (float)(*total_flux / (double)count),
                   .rays = rays};
    const int64_t chunks = (int64_t)((count + RAYS_PER_CHUNK - 1) / RAYS_PER_CHUNK);
    (void)parallel_for(threads, chunks, ray_chunk, &job);
done:
    free(w);
    free(mass);
    free(table);
    free(work);
    return rc;
}
