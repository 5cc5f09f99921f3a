/* Rectangular emitters (Lambertian rectangle, textured panel): radiance per ray, texture sampling, and the
 * quadrilateral slice of a ray family with its texel lines.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/source_internal.h"

static const fc_frame *rect_frame(const fc_source *s, double *hw, double *hh)
{
    if (s->kind == FC_SOURCE_PANEL) {
        *hw = s->u.panel.half_w, *hh = s->u.panel.half_h;
        return &s->u.panel.f;
    }
    *hw = s->u.rect.half_w, *hh = s->u.rect.half_h;
    return &s->u.rect.f;
}

/* Texel coordinate along one axis: the texture spans [−half, half] with `count` texels. */
static void texel_axis(double coord, double half, int32_t count, fc_interp interp, int32_t *i0, double *t)
{
    double f = (coord + half) / (2.0 * half) * count; /* 0 .. count */
    if (interp == FC_INTERP_NEAREST) {
        int32_t i = (int32_t)floor(f);
        *i0 = i < 0 ? 0 : (i >= count ? count - 1 : i);
        *t = 0.0;
        return;
    }
    f -= 0.5; /* centre of texel i at f = i */
    if (count == 1 || f <= 0.0) {
        *i0 = 0, *t = 0.0;
        return;
    }
    if (f >= count - 1) {
        *i0 = count - 2, *t = 1.0;
        return;
    }
    *i0 = (int32_t)floor(f);
    *t = f - *i0;
}

double panel_texture(const fc_source *s, double alpha, double beta)
{
    const int32_t cols = s->u.panel.cols, rows = s->u.panel.rows;
    int32_t i, j;
    double ti, tj;
    texel_axis(alpha, s->u.panel.half_w, cols, s->u.panel.interp, &i, &ti);
    texel_axis(beta, s->u.panel.half_h, rows, s->u.panel.interp, &j, &tj);
    const double *tx = s->u.panel.texels;
    const int32_t i1 = ti > 0.0 ? i + 1 : i, j1 = tj > 0.0 ? j + 1 : j;
    const double v00 = tx[(int64_t)j * cols + i], v10 = tx[(int64_t)j * cols + i1];
    const double v01 = tx[(int64_t)j1 * cols + i], v11 = tx[(int64_t)j1 * cols + i1];
    return s->u.panel.scale * ((1.0 - tj) * ((1.0 - ti) * v00 + ti * v10) + tj * ((1.0 - ti) * v01 + ti * v11));
}

static double rect_radiance_ray(const fc_source *s, double x, double y, double a, double b)
{
    double hw, hh, al, be;
    const fc_frame *f = rect_frame(s, &hw, &hh);
    if (!frame_hit(f, x, y, a, b, &al, &be, NULL) || fabs(al) > hw || fabs(be) > hh) {
        return 0.0;
    }
    return s->kind == FC_SOURCE_RECT ? s->u.rect.radiance : panel_texture(s, al, be);
}

int panel_levels(const fc_source *s, int axis, double *g0, double *dg, int32_t *kmax)
{
    const double half = axis ? s->u.panel.half_h : s->u.panel.half_w;
    const int32_t count = axis ? s->u.panel.rows : s->u.panel.cols;
    *dg = 2.0 * half / count;
    if (s->u.panel.interp == FC_INTERP_NEAREST) {
        *g0 = -half + *dg, *kmax = count - 2;
    } else {
        *g0 = -half + 0.5 * *dg, *kmax = count - 1;
    }
    return *kmax >= 0;
}

int32_t panel_grid_count(const fc_source *s, int axis)
{
    double g0, dg;
    int32_t kmax;
    (void)panel_levels(s, axis, &g0, &dg, &kmax);
    return kmax + 3;
}

double panel_grid_level(const fc_source *s, int axis, int32_t k)
{
    const double half = axis ? s->u.panel.half_h : s->u.panel.half_w;
    double g0, dg;
    int32_t kmax;
    (void)panel_levels(s, axis, &g0, &dg, &kmax);
    if (k <= 0) {
        return -half;
    }
    if (k > kmax + 1) {
        return half;
    }
    return g0 + (k - 1) * dg;
}

/* The texel lines of coordinate num/den as a Möbius family in u (when they are vertical) or in v at fixed u. */
static void lines_in_u(fc_lines *l, fc_aff num, fc_aff den)
{
    l->pw = num.u, l->p0 = num.c, l->qw = den.u, l->q0 = den.c;
}

static void lines_in_v(fc_lines *l, fc_aff num, fc_aff den, double u)
{
    l->pw = num.v, l->p0 = num.u * u + num.c, l->qw = den.v, l->q0 = den.u * u + den.c;
}

/* Lines of constant num/den are vertical in (u, v) when neither form depends on v. */
static int vertical(fc_aff num, fc_aff den)
{
    const double sn = fabs(num.u) + fabs(num.v), sd = fabs(den.u) + fabs(den.v) + 1e-300;
    return fabs(num.v) <= 1e-13 * sn && fabs(den.v) <= 1e-13 * sd;
}

/* … and horizontal when neither depends on u. */
static int horizontal(fc_aff num, fc_aff den)
{
    const fc_aff n2 = {num.v, num.u, num.c}, d2 = {den.v, den.u, den.c};
    return vertical(n2, d2);
}

/* u of the texel-grid vertices of a panel whose texel lines are oblique in (u, v), into u[n..cap). */
static size_t panel_vertex_breaks(const fc_slicer *sl, const fc_frame *f, double u0, double u1, double *u, size_t n,
                                  size_t cap)
{
    const fc_source *s = sl->src;
    const int oblique = (!vertical(sl->na, sl->den) && !horizontal(sl->na, sl->den)) ||
                        (!vertical(sl->nb, sl->den) && !horizontal(sl->nb, sl->den));
    const int32_t na = panel_grid_count(s, 0), nb = panel_grid_count(s, 1);
    if (!oblique || (int64_t)na * nb > PANEL_MAX_VERTICES) {
        return n;
    }
    const fc_fam *fam = &sl->fam;
    for (int32_t i = 0; i < na; ++i) {
        for (int32_t j = 0; j < nb && n < cap; ++j) {
            const double al = panel_grid_level(s, 0, i), be = panel_grid_level(s, 1, j);
            double p[3];
            for (int k = 0; k < 3; ++k) {
                p[k] = f->c[k] + al * f->e1[k] + be * f->e2[k];
            }
            const double uv = fam->c[0] + (p[0] - fam->c[0]) * (fam->zt - fam->c[2]) / (p[2] - fam->c[2]);
            if (uv > u0 && uv < u1) {
                u[n++] = uv;
            }
        }
    }
    return n;
}

static void rect_slicer_init(fc_slicer *sl)
{
    double hw, hh;
    const fc_frame *f = rect_frame(sl->src, &hw, &hh);
    planar_forms(sl, f);
    const double s = sl->sigma;
    const fc_aff na = sl->na, nb = sl->nb, dn = sl->den;
    const fc_aff hp[4] = {
        {na.u - hw * s * dn.u, na.v - hw * s * dn.v, na.c - hw * s * dn.c},
        {-na.u - hw * s * dn.u, -na.v - hw * s * dn.v, -na.c - hw * s * dn.c},
        {nb.u - hh * s * dn.u, nb.v - hh * s * dn.v, nb.c - hh * s * dn.c},
        {-nb.u - hh * s * dn.u, -nb.v - hh * s * dn.v, -nb.c - hh * s * dn.c},
    };
    for (int k = 0; k < 4; ++k) {
        sl->hp[k] = hp[k];
    }
    double cu[4], cv[4];
    planar_corners(sl, f, hw, hh, cu, cv);
    sl->ulo = fmin(fmin(cu[0], cu[1]), fmin(cu[2], cu[3]));
    sl->uhi = fmax(fmax(cu[0], cu[1]), fmax(cu[2], cu[3]));
    sl->vlo = fmin(fmin(cv[0], cv[1]), fmin(cv[2], cv[3]));
    sl->vhi = fmax(fmax(cv[0], cv[1]), fmax(cv[2], cv[3]));
    sl->constant = sl->src->kind == FC_SOURCE_RECT;
    sl->value = sl->constant ? sl->src->u.rect.radiance : 0.0;
    sl->nulines = 0;
    if (sl->src->kind != FC_SOURCE_PANEL) {
        return;
    }
    const fc_aff num[2] = {na, nb};
    for (int ax = 0; ax < 2; ++ax) {
        fc_lines *l = &sl->ulines[sl->nulines];
        if (!vertical(num[ax], dn) || !panel_levels(sl->src, ax, &l->g0, &l->dg, &l->kmax)) {
            continue;
        }
        lines_in_u(l, num[ax], dn);
        ++sl->nulines;
    }
}

/* Whether (u, v) satisfies every half-plane but `skip` (with a relative slack). */
static int inside_except(const fc_slicer *sl, double u, double v, int skip)
{
    for (int k = 0; k < 4; ++k) {
        if (k == skip) {
            continue;
        }
        const fc_aff h = sl->hp[k];
        if (aff_eval(h, u, v) > 1e-9 * (fabs(h.u * u) + fabs(h.v * v) + fabs(h.c))) {
            return 0;
        }
    }
    return 1;
}

static size_t rect_ubreaks(const fc_slicer *sl, double u0, double u1, const double *vk, size_t nvk, double *u,
                           size_t cap)
{
    double hw, hh, cu[4], cv[4];
    size_t n = 0;
    const fc_frame *f = rect_frame(sl->src, &hw, &hh);
    planar_corners(sl, f, hw, hh, cu, cv);
    for (size_t i = 0; i < 4 && n < cap; ++i) {
        if (cu[i] > u0 && cu[i] < u1) {
            u[n++] = cu[i];
        }
    }
    for (size_t j = 0; j < nvk; ++j) {
        for (int k = 0; k < 4 && n < cap; ++k) {
            const fc_aff h = sl->hp[k];
            if (h.u == 0.0) {
                continue;
            }
            const double uc = -(h.v * vk[j] + h.c) / h.u;
            if (uc > u0 && uc < u1 && inside_except(sl, uc, vk[j], k)) {
                u[n++] = uc;
            }
        }
    }
    if (sl->src->kind == FC_SOURCE_PANEL) {
        n = panel_vertex_breaks(sl, f, u0, u1, u, n, cap);
    }
    return n;
}

static void rect_slice(const fc_slicer *sl, double u, fc_slice *out)
{
    double lo = -INFINITY, hi = INFINITY;
    for (int k = 0; k < 4; ++k) {
        const fc_aff h = sl->hp[k];
        const double c = h.u * u + h.c; /* h.v·v + c ≤ 0 */
        if (h.v > 0.0) {
            hi = fmin(hi, -c / h.v);
        } else if (h.v < 0.0) {
            lo = fmax(lo, -c / h.v);
        } else if (c > 0.0) {
            lo = INFINITY;
        }
    }
    out->vlo = lo, out->vhi = hi, out->nvlines = 0;
    if (sl->src->kind != FC_SOURCE_PANEL || !(lo < hi)) {
        return;
    }
    const fc_aff num[2] = {sl->na, sl->nb};
    for (int ax = 0; ax < 2; ++ax) {
        fc_lines *l = &out->vlines[out->nvlines];
        if (vertical(num[ax], sl->den) || !panel_levels(sl->src, ax, &l->g0, &l->dg, &l->kmax)) {
            continue;
        }
        lines_in_v(l, num[ax], sl->den, u);
        ++out->nvlines;
    }
}

const fc_source_ops fc_source_rect_ops = {
    .radiance_ray = rect_radiance_ray,
    .slicer_init = rect_slicer_init,
    .ubreaks = rect_ubreaks,
    .slice = rect_slice,
};
