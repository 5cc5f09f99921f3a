/* Sampled light field on S: interpolation in (x, y, a, b), its grid lines as slice breaks, and its flux.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "filtercam/basis.h"
#include "optics/source_internal.h"

/* Sample index and weight along axis k (the coordinate is inside the sampled box). */
static void lf_axis(const fc_source *s, int k, double coord, int32_t *i0, double *t)
{
    const int32_t n = s->u.lf.n[k];
    const double f = (coord - s->u.lf.origin[k]) / s->u.lf.step[k]; /* sample i at f = i */
    if (s->u.lf.interp == FC_INTERP_NEAREST) {
        int32_t i = (int32_t)floor(f + 0.5);
        *i0 = i < 0 ? 0 : (i >= n ? n - 1 : i);
        *t = 0.0;
    } else if (n == 1 || f <= 0.0) {
        *i0 = 0, *t = 0.0;
    } else if (f >= n - 1) {
        *i0 = n - 2, *t = 1.0;
    } else {
        *i0 = (int32_t)floor(f);
        *t = f - *i0;
    }
}

static int lf_inside(const fc_source *s, int k, double coord)
{
    const double lo = s->u.lf.origin[k] - 0.5 * s->u.lf.step[k];
    return coord >= lo && coord <= lo + s->u.lf.n[k] * s->u.lf.step[k];
}

double lf_sample(const fc_source *s, double x, double y, double a, double b)
{
    const double c[4] = {x, y, a, b};
    int32_t i[4];
    double t[4];
    for (int k = 0; k < 4; ++k) {
        lf_axis(s, k, c[k], &i[k], &t[k]);
    }
    const int32_t *n = s->u.lf.n;
    double sum = 0.0;
    for (int corner = 0; corner < 16; ++corner) {
        double w = 1.0;
        int32_t j[4];
        for (int k = 0; k < 4; ++k) {
            const int up = (corner >> k) & 1;
            w *= up ? t[k] : 1.0 - t[k];
            j[k] = i[k] + up;
        }
        if (w == 0.0) {
            continue;
        }
        sum += w * s->u.lf.data[(((int64_t)j[0] * n[1] + j[1]) * n[3] + j[3]) * n[2] + j[2]];
    }
    return sum;
}

static double lf_radiance_ray(const fc_source *s, double x, double y, double a, double b)
{
    if (!lf_inside(s, 0, x) || !lf_inside(s, 1, y) || !lf_inside(s, 2, a) || !lf_inside(s, 3, b)) {
        return 0.0;
    }
    return lf_sample(s, x, y, a, b);
}

/* The w-range where k·w + c0 lies in the sampled range of axis `ax` (everything / nothing if k = 0). */
static void lf_range(const fc_source *s, int ax, double k, double c0, double *lo, double *hi)
{
    double g0, dg, glo, ghi;
    int32_t kmax;
    lf_levels(s, ax, &g0, &dg, &kmax, &glo, &ghi);
    if (k == 0.0) {
        const int in = c0 >= glo && c0 <= ghi;
        *lo = in ? -INFINITY : INFINITY, *hi = in ? INFINITY : -INFINITY;
        return;
    }
    const double w1 = (glo - c0) / k, w2 = (ghi - c0) / k;
    *lo = fmin(w1, w2), *hi = fmax(w1, w2);
}

void lf_levels(const fc_source *s, int k, double *g0, double *dg, int32_t *kmax, double *edge_lo, double *edge_hi)
{
    *dg = s->u.lf.step[k];
    if (s->u.lf.interp == FC_INTERP_NEAREST) {
        *g0 = s->u.lf.origin[k] + 0.5 * *dg, *kmax = s->u.lf.n[k] - 2;
    } else {
        *g0 = s->u.lf.origin[k], *kmax = s->u.lf.n[k] - 1;
    }
    *edge_lo = s->u.lf.origin[k] - 0.5 * *dg;
    *edge_hi = *edge_lo + s->u.lf.n[k] * *dg;
}

/* Grid lines of axis `ax` as the level set of k·w + c0. */
static void lf_lines(const fc_source *s, int ax, double k, double c0, fc_lines *l)
{
    double lo, hi;
    l->pw = k, l->p0 = c0, l->qw = 0.0, l->q0 = 1.0;
    lf_levels(s, ax, &l->g0, &l->dg, &l->kmax, &lo, &hi);
}

static void lf_slicer_init(fc_slicer *sl)
{
    const fc_fam *f = &sl->fam;
    double l1, h1, l2, h2;
    lf_range(sl->src, 0, f->xk, f->x0, &l1, &h1);
    lf_range(sl->src, 2, f->ak, f->a0, &l2, &h2);
    sl->ulo = fmax(l1, l2), sl->uhi = fmin(h1, h2);
    lf_range(sl->src, 1, f->xk, f->y0, &l1, &h1);
    lf_range(sl->src, 3, f->ak, f->b0, &l2, &h2);
    sl->vlo = fmax(l1, l2), sl->vhi = fmin(h1, h2);
    sl->visible = sl->ulo < sl->uhi && sl->vlo < sl->vhi;
    sl->constant = 0;
    sl->nulines = 0;
    if (f->xk != 0.0) {
        lf_lines(sl->src, 0, f->xk, f->x0, &sl->ulines[sl->nulines++]);
    }
    if (f->ak != 0.0) {
        lf_lines(sl->src, 2, f->ak, f->a0, &sl->ulines[sl->nulines++]);
    }
}

static size_t lf_ubreaks(const fc_slicer *sl, double u0, double u1, const double *vk, size_t nvk, double *u, size_t cap)
{
    return 0; /* all breaks are grid lines (ulines); the range ends are ulo, uhi */
}

static void lf_slice(const fc_slicer *sl, double u, fc_slice *out)
{
    const fc_fam *f = &sl->fam;
    double l1, h1, l2, h2;
    lf_range(sl->src, 1, f->xk, f->y0, &l1, &h1);
    lf_range(sl->src, 3, f->ak, f->b0, &l2, &h2);
    out->vlo = fmax(l1, l2), out->vhi = fmin(h1, h2);
    out->nvlines = 0;
    if (f->xk != 0.0) {
        lf_lines(sl->src, 1, f->xk, f->y0, &out->vlines[out->nvlines++]);
    }
    if (f->ak != 0.0) {
        lf_lines(sl->src, 3, f->ak, f->b0, &out->vlines[out->nvlines++]);
    }
}

static double lf_cell_weight(const fc_source *s, int32_t i, int32_t j, double a0, double a1, double b0, double b1,
                             const double *xg, const double *wg, int32_t ng);

/* ∫ φ_i(a)·φ_j(b)·cos⁴θ da db for the interpolation basis functions φ of samples i (along a), j (along b). */
static double lf_direction_weight(const fc_source *s, int32_t i, int32_t j, const double *xg, const double *wg,
                                  int32_t ng)
{
    double lim[2][4];
    int32_t np[2];
    const int axis[2] = {2, 3};
    const int32_t idx[2] = {i, j};
    for (int q = 0; q < 2; ++q) { /* support of φ, split where it is not smooth */
        const int k = axis[q];
        const double o = s->u.lf.origin[k], st = s->u.lf.step[k];
        const int32_t n = s->u.lf.n[k];
        const double lo = o - 0.5 * st, hi = o + (n - 0.5) * st, c = o + idx[q] * st;
        if (s->u.lf.interp == FC_INTERP_NEAREST) {
            lim[q][0] = c - 0.5 * st, lim[q][1] = c + 0.5 * st, np[q] = 1;
        } else {
            lim[q][0] = idx[q] == 0 ? lo : c - st;
            lim[q][1] = c;
            lim[q][2] = idx[q] == n - 1 ? hi : c + st;
            np[q] = 2;
        }
    }
    /* cos⁴θ varies on the scale of one unit of slope: pieces of at most 1/8 keep the rule at rounding level */
    double sum = 0.0;
    for (int32_t pa = 0; pa < np[0]; ++pa) {
        for (int32_t pb = 0; pb < np[1]; ++pb) {
            const int32_t na = (int32_t)ceil((lim[0][pa + 1] - lim[0][pa]) * 8.0);
            const int32_t nb = (int32_t)ceil((lim[1][pb + 1] - lim[1][pb]) * 8.0);
            for (int32_t sa = 0; sa < na; ++sa) {
                for (int32_t sb = 0; sb < nb; ++sb) {
                    sum += lf_cell_weight(s, i, j, lim[0][pa] + (lim[0][pa + 1] - lim[0][pa]) * sa / na,
                                          lim[0][pa] + (lim[0][pa + 1] - lim[0][pa]) * (sa + 1) / na,
                                          lim[1][pb] + (lim[1][pb + 1] - lim[1][pb]) * sb / nb,
                                          lim[1][pb] + (lim[1][pb + 1] - lim[1][pb]) * (sb + 1) / nb, xg, wg, ng);
                }
            }
        }
    }
    return sum;
}

/* ∫∫ φ_i(a)·φ_j(b)·cos⁴θ over [a0, a1] × [b0, b1] (φ smooth there) by Gauss–Legendre. */
/* ∫∫ φ_i(a)·φ_j(b)·cos⁴θ over [a0, a1] × [b0, b1] (φ smooth there) by Gauss–Legendre. */
static double lf_cell_weight(const fc_source *s, int32_t i, int32_t j, double a0, double a1, double b0, double b1,
                             const double *xg, const double *wg, int32_t ng)
{
    const double ca = 0.5 * (a0 + a1), ha = 0.5 * (a1 - a0), cb = 0.5 * (b0 + b1), hb = 0.5 * (b1 - b0);
    const double ai = s->u.lf.origin[2] + i * s->u.lf.step[2], bj = s->u.lf.origin[3] + j * s->u.lf.step[3];
    double sum = 0.0;
    for (int32_t p = 0; p < ng; ++p) {
        for (int32_t q = 0; q < ng; ++q) {
            const double a = ca + ha * xg[p], b = cb + hb * xg[q];
            double w = 1.0;
            if (s->u.lf.interp == FC_INTERP_LINEAR) { /* clamped hats: flat beyond the first and last sample */
                const int flat_a = (i == 0 && a < ai) || (i == s->u.lf.n[2] - 1 && a > ai);
                const int flat_b = (j == 0 && b < bj) || (j == s->u.lf.n[3] - 1 && b > bj);
                w = (flat_a ? 1.0 : 1.0 - fabs(a - ai) / s->u.lf.step[2]) *
                    (flat_b ? 1.0 : 1.0 - fabs(b - bj) / s->u.lf.step[3]);
            }
            const double c2 = 1.0 / (1.0 + a * a + b * b);
            sum += ha * hb * wg[p] * wg[q] * w * c2 * c2;
        }
    }
    return sum;
}

double lf_flux(const fc_source *s)
{
    /* flux = ∫ L cos⁴θ da db dx dy; both interpolations integrate to step·Σ samples along x and y */
    const int32_t *n = s->u.lf.n;
    double xg[12], wg[12];
    (void)fc_gauss_legendre(12, xg, wg);
    double total = 0.0;
    for (int32_t i = 0; i < n[2]; ++i) {
        for (int32_t j = 0; j < n[3]; ++j) {
            double sum = 0.0;
            for (int32_t iy = 0; iy < n[1]; ++iy) {
                for (int32_t ix = 0; ix < n[0]; ++ix) {
                    sum += s->u.lf.data[(((int64_t)ix * n[1] + iy) * n[3] + j) * n[2] + i];
                }
            }
            if (sum != 0.0) {
                total += sum * lf_direction_weight(s, i, j, xg, wg, 12);
            }
        }
    }
    return total * s->u.lf.step[0] * s->u.lf.step[1] * FC_MM2_TO_M2;
}

const fc_source_ops fc_source_lightfield_ops = {
    .radiance_ray = lf_radiance_ray,
    .slicer_init = lf_slicer_init,
    .ubreaks = lf_ubreaks,
    .slice = lf_slice,
};
