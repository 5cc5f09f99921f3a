/* Near-field illuminance at points below S: a quadrature over the positions of the light field, each position's
 * basis function sub-sampled `oversample` times per axis, the radiance of the ray to the point interpolated in
 * direction. Derivation and error: docs/photometry.md §4.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filtercam/photometry.h"
#include "optics/parallel.h"
#include "photometry/lf_axis.h"

/* One sub-sample of a position axis: coordinate, weight (mm), its sample, and where the ray to the current point
 * falls in the direction axis (inside = 0: outside the measured directions). */
typedef struct axis_tap {
    double c, w;
    int32_t node, i0, inside;
    double t;
} axis_tap;

#define ILLUM_TILE 64 /* points per work item */

typedef struct illum_job {
    const fc_lf_view *lf;
    const double *points;
    int64_t count;
    double n[3];
    int32_t q;
    double *sub_u, *sub_w; /* [kind][q]: sub-sample offsets (steps) and weights (sum 1) for 4 node kinds */
    axis_tap *taps;        /* per worker: ILLUM_TILE·(nx + ny)·q */
    double *patch;         /* per worker: na·nb (variance only) */
    double *e, *e_var;
} illum_job;

enum { KIND_SINGLE, KIND_FIRST, KIND_INNER, KIND_LAST };

static int node_kind(int32_t k, int32_t n)
{
    if (n == 1) {
        return KIND_SINGLE;
    }
    return k == 0 ? KIND_FIRST : (k == n - 1 ? KIND_LAST : KIND_INNER);
}

/* Sub-sample offsets: q = 1 is the node itself (weight 1 = the mass of every φ_k); q > 1 the midpoints of q
 * equal cells over the support, weighted by φ and renormalised to the exact mass 1. */
static void sub_rule(int kind, int32_t q, double *u, double *w)
{
    if (q == 1) {
        u[0] = 0.0;
        w[0] = 1.0;
        return;
    }
    const int32_t k = kind == KIND_SINGLE || kind == KIND_FIRST ? 0 : 1;
    const int32_t n = kind == KIND_SINGLE ? 1 : (kind == KIND_LAST ? 2 : 3);
    const double lo = -lf_axis_extent_left(k), hi = lf_axis_extent_right(k, n), h = (hi - lo) / q;
    double sum = 0.0;
    for (int32_t i = 0; i < q; ++i) {
        u[i] = lo + (i + 0.5) * h;
        w[i] = lf_axis_phi(k, n, u[i]) * h;
        sum += w[i];
    }
    for (int32_t i = 0; i < q; ++i) {
        w[i] /= sum;
    }
}

/* The taps of one position axis for the point coordinate pc at height H below S. */
static void axis_taps(const illum_job *job, int32_t npos, double p0, double dp, int32_t ndir, double d0, double dd,
                      double pc, double height, axis_tap *out)
{
    const int32_t q = job->q;
    for (int32_t k = 0; k < npos; ++k) {
        const int kind = node_kind(k, npos);
        for (int32_t s = 0; s < q; ++s) {
            axis_tap *t = &out[k * q + s];
            t->c = p0 + ((double)k + job->sub_u[kind * q + s]) * dp;
            t->w = job->sub_w[kind * q + s] * dp;
            t->node = k;
            t->inside = lf_axis_locate((pc - t->c) / height, d0, dd, ndir, &t->i0, &t->t);
        }
    }
}

/* The contribution of position sample (P, Q) to the point pt (height H below S) with its axis taps: added to *e,
 * and with patch (variance wanted) the squared weights per direction sample to *var. */
static void node_term(const illum_job *job, const double *pt, double height, const axis_tap *tx, const axis_tap *ty,
                      int32_t P, int32_t Q, double *patch, double *e, double *var)
{
    const fc_lf_view *lf = job->lf;
    const int32_t q = job->q, na = lf->na, nb = lf->nb;
    const int64_t ndir = (int64_t)na * nb;
    const float *L = &lf->values[((int64_t)P * lf->ny + Q) * ndir];
    int32_t imin = na, imax = -1, jmin = nb, jmax = -1;
    for (int32_t sx = 0; sx < q; ++sx) {
        const axis_tap *a = &tx[P * q + sx];
        if (!a->inside) {
            continue;
        }
        const double ux = a->c - pt[0];
        for (int32_t sy = 0; sy < q; ++sy) {
            const axis_tap *b = &ty[Q * q + sy];
            if (!b->inside) {
                continue;
            }
            const double uy = b->c - pt[1];
            const double r2 = ux * ux + uy * uy + height * height;
            const double facing = ux * job->n[0] + uy * job->n[1] + height * job->n[2]; /* R·cosθ_r */
            if (facing <= 0.0) {
                continue; /* reaches the back of the surface */
            }
            /* cosθ_r·cosθ_S/R² = (R cosθ_r)(R cosθ_S)/R⁴ with R cosθ_S = H: no square root */
            const double k = a->w * b->w * facing * height / (r2 * r2);
            const double w00 = k * (1.0 - a->t) * (1.0 - b->t), w10 = k * a->t * (1.0 - b->t);
            const double w01 = k * (1.0 - a->t) * b->t, w11 = k * a->t * b->t;
            const int64_t base = (int64_t)b->i0 * na + a->i0;
            if (!patch) {
                *e += w00 * L[base];
                if (a->t > 0.0) {
                    *e += w10 * L[base + 1];
                }
                if (b->t > 0.0) {
                    *e += w01 * L[base + na];
                    if (a->t > 0.0) {
                        *e += w11 * L[base + na + 1];
                    }
                }
                continue;
            }
            /* grow the dirty rectangle of the patch to this tap's 2 × 2 samples, clearing the cells it gains */
            const int32_t i1 = a->t > 0.0 ? a->i0 + 1 : a->i0, j1 = b->t > 0.0 ? b->i0 + 1 : b->i0;
            const int32_t ni0 = a->i0 < imin ? a->i0 : imin, ni1 = i1 > imax ? i1 : imax;
            const int32_t nj0 = b->i0 < jmin ? b->i0 : jmin, nj1 = j1 > jmax ? j1 : jmax;
            if (ni0 != imin || ni1 != imax || nj0 != jmin || nj1 != jmax) {
                for (int32_t jj = nj0; jj <= nj1; ++jj) {
                    for (int32_t ii = ni0; ii <= ni1; ++ii) {
                        if (jj < jmin || jj > jmax || ii < imin || ii > imax) {
                            patch[(int64_t)jj * na + ii] = 0.0;
                        }
                    }
                }
                imin = ni0, imax = ni1, jmin = nj0, jmax = nj1;
            }
            patch[base] += w00;
            if (a->t > 0.0) {
                patch[base + 1] += w10;
            }
            if (b->t > 0.0) {
                patch[base + na] += w01;
                if (a->t > 0.0) {
                    patch[base + na + 1] += w11;
                }
            }
        }
    }
    if (!patch) {
        return;
    }
    const float *V = &lf->variance[((int64_t)P * lf->ny + Q) * ndir];
    for (int32_t j = jmin; j <= jmax; ++j) {
        for (int32_t i = imin; i <= imax; ++i) {
            const double w = patch[(int64_t)j * na + i];
            *e += w * L[(int64_t)j * na + i];
            *var += w * w * V[(int64_t)j * na + i];
        }
    }
}

/* A tile of neighbouring points, position samples outermost: consecutive points read the same few direction
 * samples of each position, so the light field streams through the cache once per tile, not once per point. */
static void illum_tile(void *ctx, int64_t tile, int32_t worker)
{
    const illum_job *job = ctx;
    const fc_lf_view *lf = job->lf;
    const int64_t first = tile * ILLUM_TILE;
    const int32_t n = (int32_t)(first + ILLUM_TILE <= job->count ? ILLUM_TILE : job->count - first);
    const size_t per_point = (size_t)(lf->nx + lf->ny) * (size_t)job->q;
    axis_tap *taps = &job->taps[(size_t)worker * ILLUM_TILE * per_point];
    double *patch = job->e_var ? &job->patch[(size_t)worker * (size_t)lf->na * (size_t)lf->nb] : NULL;
    double e[ILLUM_TILE] = {0}, var[ILLUM_TILE] = {0};
    for (int32_t t = 0; t < n; ++t) {
        const double *pt = &job->points[3 * (first + t)];
        axis_tap *tx = taps + (size_t)t * per_point;
        axis_taps(job, lf->nx, lf->x0, lf->dx, lf->na, lf->a0, lf->da, pt[0], -pt[2], tx);
        axis_taps(job, lf->ny, lf->y0, lf->dy, lf->nb, lf->b0, lf->db, pt[1], -pt[2], tx + (size_t)lf->nx * job->q);
    }
    for (int32_t P = 0; P < lf->nx; ++P) {
        for (int32_t Q = 0; Q < lf->ny; ++Q) {
            for (int32_t t = 0; t < n; ++t) {
                const axis_tap *tx = taps + (size_t)t * per_point;
                node_term(job, &job->points[3 * (first + t)], -job->points[3 * (first + t) + 2], tx,
                          tx + (size_t)lf->nx * job->q, P, Q, patch, &e[t], &var[t]);
            }
        }
    }
    for (int32_t t = 0; t < n; ++t) {
        job->e[first + t] = e[t];
        if (job->e_var) {
            job->e_var[first + t] = var[t];
        }
    }
}

fc_result fc_lf_illuminance(const fc_lf_view *lf, const double *points, size_t count, const double normal[3],
                            int32_t oversample, int32_t threads, double *e, double *e_var)
{
    fc_result rc = fc_lf_validate(lf, NULL, 0);
    if (rc != FC_OK) {
        return rc;
    }
    if (!points || !normal || !e) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (e_var && !lf->variance) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (oversample < 1 || oversample > 64 || threads < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double nn = sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    if (!(isfinite(nn) && nn > 0.0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t k = 0; k < count; ++k) {
        if (!(isfinite(points[3 * k]) && isfinite(points[3 * k + 1]) && points[3 * k + 2] < 0.0)) {
            return FC_ERR_INVALID_ARGUMENT; /* every point must lie downstream of S (z < 0) */
        }
    }
    if (count == 0) {
        return FC_OK;
    }
    if (threads > 256) {
        threads = 256;
    }
    illum_job job = {.lf = lf, .points = points, .count = (int64_t)count, .q = oversample, .e = e, .e_var = e_var};
    for (int k = 0; k < 3; ++k) {
        job.n[k] = normal[k] / nn;
    }
    const size_t q = (size_t)oversample, ntaps = (size_t)(lf->nx + lf->ny) * q;
    job.sub_u = malloc(8 * q * sizeof(double));
    job.taps = malloc((size_t)threads * ILLUM_TILE * ntaps * sizeof(axis_tap));
    job.patch = e_var ? malloc((size_t)threads * (size_t)lf->na * (size_t)lf->nb * sizeof(double)) : NULL;
    if (!job.sub_u || !job.taps || (e_var && !job.patch)) {
        rc = FC_ERR_NO_MEMORY;
    } else {
        job.sub_w = job.sub_u + 4 * q;
        for (int kind = 0; kind < 4; ++kind) {
            sub_rule(kind, oversample, &job.sub_u[kind * q], &job.sub_w[kind * q]);
        }
        (void)parallel_for(threads, ((int64_t)count + ILLUM_TILE - 1) / ILLUM_TILE, illum_tile, &job);
    }
    free(job.sub_u);
    free(job.taps);
    free(job.patch);
    return rc;
}
