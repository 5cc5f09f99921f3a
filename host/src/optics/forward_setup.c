/* Forward-model setup: option defaults and checks, head filters, flattening of sums, the geometric term.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <string.h>

#include "optics/forward_internal.h"
#include "optics/image_interp.h"

#define SHADOW_LINES_MAX 256 /* per axis: the cells' cuts (more only refine less) */

fc_result fc_forward_options_default(fc_forward_options *opt)
{
    if (!opt) {
        return FC_ERR_NULL_ARGUMENT;
    }
    opt->order = 6;
    opt->pixel = FC_PIXEL_CENTRE;
    opt->sub_order = 3;
    opt->tol = 0.0;
    opt->max_depth = 12;
    opt->threads = 1;
    opt->image_tol = 1e-5;
    return FC_OK;
}

static fc_result options_validate(const fc_forward_options *o)
{
    if (!o) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (o->order < 1 || o->order > FC_QUAD_MAX_ORDER || o->sub_order < 1 || o->sub_order > FC_QUAD_MAX_ORDER) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (o->pixel != FC_PIXEL_CENTRE && o->pixel != FC_PIXEL_AVERAGE) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!(o->tol >= 0.0) || !isfinite(o->tol) || o->max_depth < 0 || o->max_depth > 30) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (o->threads < 1 || o->threads > 256) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!(o->image_tol >= 0.0) || !isfinite(o->image_tol)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return FC_OK;
}

fc_result fc_filter_open(double half_width, fc_filter1d *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!(half_width > 0.0) || !isfinite(half_width)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memset(out, 0, sizeof *out);
    out->x0 = -half_width;
    out->step = 2.0 * half_width;
    out->npieces = 1;
    out->degree = 0;
    out->coef[0][0] = 1.0;
    return FC_OK;
}

/* Sampled range of a profile: 9 points per piece (ends included). */
static void profile_range(const fc_filter1d *f, double *lo, double *hi)
{
    *lo = INFINITY, *hi = -INFINITY;
    for (int32_t p = 0; p < f->npieces; ++p) {
        for (int k = 0; k <= 8; ++k) {
            const double x = f->x0 + (p + (k < 8 ? k / 8.0 : 1.0 - 1e-12)) * f->step;
            const double v = fc_filter_eval(f, x);
            *lo = fmin(*lo, v), *hi = fmax(*hi, v);
        }
    }
}

fc_result fc_head_filter_validate(const fc_head_filter *filter)
{
    if (!filter) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (filter->scaling == FC_FILTER_PINHOLE) {
        return FC_OK;
    }
    if (filter->scaling != FC_FILTER_DUAL && filter->scaling != FC_FILTER_TRANSMISSION) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!filter->fx) {
        return FC_ERR_NULL_ARGUMENT;
    }
    const fc_filter1d *fy = filter->fy ? filter->fy : filter->fx;
    fc_result r = fc_filter_validate(filter->fx);
    if (r == FC_OK) {
        r = fc_filter_validate(fy);
    }
    if (r != FC_OK) {
        return r;
    }
    if (filter->scaling == FC_FILTER_TRANSMISSION) {
        if (!(filter->kappa > 0.0) || !isfinite(filter->kappa)) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        double xl, xh, yl, yh;
        profile_range(filter->fx, &xl, &xh);
        profile_range(fy, &yl, &yh);
        const double c[4] = {xl * yl, xl * yh, xh * yl, xh * yh};
        for (int k = 0; k < 4; ++k) {
            const double t = filter->kappa * c[k];
            if (t < -1e-12 || t > 1.0 + 1e-12) {
                return FC_ERR_INVALID_ARGUMENT; /* not a physical film */
            }
        }
    }
    return FC_OK;
}

static fc_result flatten(const fc_source *s, double w, int depth, fc_leaf *leaves, size_t *n)
{
    if (depth > FC_SOURCE_MAX_DEPTH) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (s->kind != FC_SOURCE_SUM) {
        if (*n >= FC_FORWARD_MAX_LEAVES) {
            return FC_ERR_CAPACITY;
        }
        leaves[*n].src = s;
        leaves[(*n)++].w = w;
        return FC_OK;
    }
    for (size_t i = 0; i < s->u.sum.count; ++i) {
        const double wi = s->u.sum.weights ? s->u.sum.weights[i] : 1.0;
        fc_result r = flatten(s->u.sum.parts[i], w * wi, depth + 1, leaves, n);
        if (r != FC_OK) {
            return r;
        }
    }
    return FC_OK;
}

fc_result head_ctx_init(fc_head_ctx *h, const fc_source *src, const fc_scan_geometry *g, int32_t m, int32_t n,
                        const fc_head_filter *filter, const fc_forward_options *opt)
{
    if (!h || !src || !g || !filter || !opt) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_geometry_validate(g);
    if (r == FC_OK) {
        r = options_validate(opt);
    }
    if (r == FC_OK) {
        r = fc_head_filter_validate(filter);
    }
    if (r == FC_OK) {
        r = fc_source_validate(src);
    }
    if (r != FC_OK) {
        return r;
    }
    if (m < 0 || m >= g->nx || n < 0 || n >= g->ny) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    h->g = *g;
    h->opt = *opt;
    h->xm = g->x0 + m * g->h;
    h->yn = g->y0 + n * g->h;
    h->pinhole = filter->scaling == FC_FILTER_PINHOLE;
    if (!h->pinhole) {
        const double sx = filter->scaling == FC_FILTER_DUAL ? 1.0 / g->h : filter->kappa;
        const double sy = filter->scaling == FC_FILTER_DUAL ? 1.0 / g->h : 1.0;
        axis_filter(&h->kx, filter->fx, h->xm, g->h, sx);
        axis_filter(&h->ky, filter->fy ? filter->fy : filter->fx, h->yn, g->h, sy);
    }
    r = quad_init(&h->quad, opt->order, opt->tol, opt->max_depth);
    if (r == FC_OK) {
        r = quad_init(&h->sub, opt->sub_order, opt->tol, opt->max_depth);
    }
    if (r == FC_OK) {
        r = quad_init(&h->pix, opt->order < 4 ? opt->order : 4, 0.0, 0);
    }
    if (r != FC_OK) {
        return r;
    }
    h->nleaves = 0;
    return flatten(src, 1.0, 1, h->leaves, &h->nleaves);
}

fc_result scan_heads(const fc_scan_geometry *g, double *out, size_t out_len, fc_head_fn fn, const void *ctx)
{
    if (!out || !g) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_geometry_validate(g);
    if (r != FC_OK) {
        return r;
    }
    const size_t img = (size_t)g->width * (size_t)g->height;
    if (out_len / img < (size_t)g->nx * (size_t)g->ny) {
        return FC_ERR_CAPACITY;
    }
    for (int32_t m = 0; m < g->nx && r == FC_OK; ++m) {
        for (int32_t n = 0; n < g->ny && r == FC_OK; ++n) {
            r = fn(ctx, m, n, out + ((size_t)m * g->ny + n) * img, img);
        }
    }
    return r;
}

void head_pixel_rect(const fc_head_ctx *h, int32_t i, int32_t j, double r[4])
{
    const double px = h->g.pitch_x, py = h->g.pitch_y;
    r[0] = (i - 0.5 * h->g.width) * px;
    r[1] = r[0] + px;
    r[2] = (j - 0.5 * h->g.height) * py;
    r[3] = r[2] + py;
}

static double pixel_value_at(const void *ctx, int32_t i, int32_t j)
{
    const head_image *im = ctx;
    double r[4];
    head_pixel_rect(im->h, i, j, r);
    return im->fn(im->h, r, im->ctx);
}

static double density_at(const void *ctx, int32_t i, int32_t j)
{
    const head_image *im = ctx;
    double r[4];
    head_pixel_rect(im->h, i, j, r);
    return im->density(im->h, r, im->ctx);
}

fc_result head_render(const fc_head_ctx *h, head_pixel_fn fn, head_pixel_fn density, const void *ctx, double *out)
{
    /* lattice pixels at most one filter piece apart: the pieces' shadows are the scale of the image's kinks */
    double span = INFINITY;
    if (!h->pinhole) {
        span = fmin(h->kx.f->step * h->g.h / h->g.pitch_x, h->ky.f->step * h->g.h / h->g.pitch_y);
    }
    const double tol = h->pinhole ? 0.0 : h->opt.image_tol; /* a pinhole image is as sharp as the source */
    const head_image im = {h, fn, density, ctx};
    double lx[SHADOW_LINES_MAX], ly[SHADOW_LINES_MAX];
    const interp_cuts cuts = {lx, ly, tol > 0.0 ? shadow_lines(h, 0, lx, SHADOW_LINES_MAX) : 0,
                              tol > 0.0 ? shadow_lines(h, 1, ly, SHADOW_LINES_MAX) : 0};
    return image_interpolated(h->g.width, h->g.height, pixel_value_at, density ? density_at : NULL, &im, tol,
                              span >= 1e6   ? 1000000
                              : span >= 1.0 ? (int32_t)span
                                            : 1,
                              h->opt.threads, &cuts, out);
}

fc_result fc_geometric_term(const double p[3], const double q[3], double *g_cos4, double *g_two_cos)
{
    if (!p || !q || !g_cos4 || !g_two_cos) {
        return FC_ERR_NULL_ARGUMENT;
    }
    for (int k = 0; k < 3; ++k) {
        if (!isfinite(p[k]) || !isfinite(q[k])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    const double d = p[2] - q[2];
    if (!(d > 0.0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double v[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
    const double r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], r = sqrt(r2);
    const double a = v[0] / d, b = v[1] / d, c2 = 1.0 / (1.0 + a * a + b * b);
    *g_cos4 = c2 * c2 / (d * d);
    /* normals: +z on M (facing the filter), −z on S (facing the sensor) */
    const double cos_m = v[2] / r, cos_s = -(-v[2]) / r;
    *g_two_cos = cos_m * cos_s / r2;
    return FC_OK;
}
