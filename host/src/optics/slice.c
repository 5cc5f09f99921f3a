/* Slicer dispatch: per-family preparation, u-breaks and slices through the kind's table (fc_source_ops), and the
 * radiance lookups of the textured kinds.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/source_internal.h"

void slicer_init(fc_slicer *sl, const fc_source *src, const fc_fam *fam)
{
    sl->src = src;
    sl->fam = *fam;
    sl->visible = 1;
    sl->constant = 0;
    sl->value = 0.0;
    sl->nulines = 0;
    sl->ulo = -INFINITY, sl->uhi = INFINITY;
    sl->vlo = -INFINITY, sl->vhi = INFINITY;
    sl->sqrt_ends = 0;
    const fc_source_ops *ops = source_ops(src);
    if (ops) {
        ops->slicer_init(sl);
    } else {
        sl->visible = 0; /* points and sums are handled by the callers */
    }
    if (sl->constant && sl->value == 0.0) {
        sl->visible = 0;
    }
}

size_t slicer_ubreaks(const fc_slicer *sl, double u0, double u1, const double *vk, size_t nvk, double *u, size_t cap)
{
    const fc_source_ops *ops = source_ops(sl->src);
    return ops ? ops->ubreaks(sl, u0, u1, vk, nvk, u, cap) : 0;
}

void slicer_slice(const fc_slicer *sl, double u, fc_slice *out)
{
    out->u = u;
    const fc_source_ops *ops = source_ops(sl->src);
    if (ops) {
        ops->slice(sl, u, out);
    } else {
        out->vlo = out->vhi = 0.0, out->nvlines = 0;
    }
}

double slicer_radiance(const fc_slicer *sl, const fc_slice *s, double v)
{
    if (sl->constant) {
        return sl->value;
    }
    const double u = s->u;
    const fc_source *src = sl->src;
    switch (src->kind) {
    case FC_SOURCE_PANEL: {
        const double dn = aff_eval(sl->den, u, v);
        return panel_texture(src, aff_eval(sl->na, u, v) / dn, aff_eval(sl->nb, u, v) / dn);
    }
    case FC_SOURCE_LED: {
        const fc_fam *f = &sl->fam;
        const double wx = u - f->c[0], wy = v - f->c[1], wz = f->zt - f->c[2];
        const double den = sl->sigma * aff_eval(sl->den, u, v); /* cos θ′ times the ray's length */
        return den > 0.0 ? led_radiance_sq(src, den * den / (wx * wx + wy * wy + wz * wz)) : 0.0;
    }
    case FC_SOURCE_LIGHTFIELD: {
        const fc_fam *f = &sl->fam;
        return lf_sample(src, f->xk * u + f->x0, f->xk * v + f->y0, f->ak * u + f->a0, f->ak * v + f->b0);
    }
    default:
        return 0.0;
    }
}
