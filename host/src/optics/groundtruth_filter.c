/* Ground truth for sources defined on S (sampled light fields) and point sources: an integral over the filter
 * (x, y) of the filter-weighted integral over the pixel (s, t), with every break of the integrand explicit.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/forward_internal.h"

typedef struct gtf {
    const fc_head_ctx *h;
    const fc_source *src;
    const double *r; /* pixel rectangle, sensor-local */
    int approx;
    double x, y, s; /* the outer coordinates fixed so far */
} gtf;

/* The geometric term G = 1/(d²(1 + a² + b²)²) of slopes (a, b). */
static double g_term(const gtf *c, double a, double b)
{
    const double t = 1.0 + a * a + b * b, d = c->h->g.d;
    return 1.0 / (d * d * t * t);
}

/* ---- sampled light field: x → y → s → t ---- */

static double lf_t(const void *ctx, double t)
{
    const gtf *c = ctx;
    const double d = c->h->g.d;
    const double a = (c->h->xm + c->s - c->x) / d, b = (c->h->yn + t - c->y) / d;
    double l = 0.0;
    (void)fc_source_radiance(c->src, c->x, c->y, a, b, &l);
    return c->approx ? l : l * g_term(c, a, b); /* exact: ∫∫G·L ds dt; approximate: ∫∫L ds dt */
}

/* A walk over sensor coordinate w ∈ [lo, hi] (clipped to the slope box) whose slope (centre + w − pos)/d
 * crosses the grid of light-field axis k (2: a, 3: b). */
static void lf_sensor_walk(const gtf *c, int k, double centre, double pos, double lo, double hi, fc_lines *l,
                           fc_walk *w)
{
    const double d = c->h->g.d;
    double elo, ehi;
    lf_levels(c->src, k, &l->g0, &l->dg, &l->kmax, &elo, &ehi);
    l->pw = 1.0 / d, l->p0 = (centre - pos) / d, l->qw = 0.0, l->q0 = 1.0;
    w->q = &c->h->pix;
    w->lo = fmax(lo, elo * d + pos - centre);
    w->hi = fmin(hi, ehi * d + pos - centre);
    w->lines[0] = l;
    w->nlines = 1;
}

static double lf_s(const void *ctx, double s)
{
    gtf c = *(const gtf *)ctx;
    c.s = s;
    fc_lines l;
    fc_walk w = {0};
    lf_sensor_walk(&c, 3, c.h->yn, c.y, c.r[2], c.r[3], &l, &w);
    w.f = lf_t, w.ctx = &c;
    return walk_integrate(&w, 0.0);
}

static double lf_y(const void *ctx, double y)
{
    gtf c = *(const gtf *)ctx;
    c.y = y;
    const double wy = axis_value(&c.h->ky, y);
    if (wy == 0.0) {
        return 0.0;
    }
    fc_lines l;
    fc_walk w = {0};
    lf_sensor_walk(&c, 2, c.h->xm, c.x, c.r[0], c.r[1], &l, &w);
    w.f = lf_s, w.ctx = &c;
    return wy * walk_integrate(&w, 0.0);
}

/* A walk over filter coordinate along axis 0 (x) or 1 (y): filter knots, the light field's position grid, and
 * the positions where a pixel edge's slope crosses the slope grid (and the slope box edges). */
static double lf_filter_walk(const gtf *c, int axis, fc_fn1 f)
{
    const fc_head_ctx *h = c->h;
    const fc_axis_w *kw = axis ? &h->ky : &h->kx;
    const double centre = axis ? h->yn : h->xm, d = h->g.d;
    const double e0 = axis ? c->r[2] : c->r[0], e1 = axis ? c->r[3] : c->r[1];
    fc_lines lp, la[2];
    double plo, phi, alo, ahi;
    lf_levels(c->src, axis, &lp.g0, &lp.dg, &lp.kmax, &plo, &phi);
    lp.pw = 1.0, lp.p0 = 0.0, lp.qw = 0.0, lp.q0 = 1.0;
    double br[4];
    const double edge[2] = {e0, e1};
    for (int e = 0; e < 2; ++e) {
        lf_levels(c->src, axis + 2, &la[e].g0, &la[e].dg, &la[e].kmax, &alo, &ahi);
        la[e].pw = -1.0 / d, la[e].p0 = (centre + edge[e]) / d, la[e].qw = 0.0, la[e].q0 = 1.0;
        br[2 * e] = centre + edge[e] - alo * d, br[2 * e + 1] = centre + edge[e] - ahi * d;
    }
    brk_sort(br, 4);
    fc_walk w = {.q = &h->quad,
                 .lo = fmax(kw->lo, plo),
                 .hi = fmin(kw->hi, phi),
                 .knots = kw,
                 .br = br,
                 .nbr = 4,
                 .lines = {&lp, &la[0], &la[1]},
                 .nlines = 3,
                 .f = f,
                 .ctx = c};
    return walk_integrate(&w, 0.0);
}

static double lf_x(const void *ctx, double x)
{
    gtf c = *(const gtf *)ctx;
    c.x = x;
    const double wx = axis_value(&c.h->kx, x);
    return wx == 0.0 ? 0.0 : wx * lf_filter_walk(&c, 1, lf_y);
}

/* ---- point source: x → y over the pixel's preimage on S ---- */

static double pt_y(const void *ctx, double y)
{
    const gtf *c = ctx;
    const double *p = c->src->u.point.p;
    const double dx = c->x - p[0], dy = y - p[1], r2 = dx * dx + dy * dy + p[2] * p[2];
    const double es = c->src->u.point.intensity * (p[2] / sqrt(r2)) / (r2 * FC_MM2_TO_M2); /* E on S */
    /* the ray through (x, y) lands in the pixel: ∫∫G·L ds dt = E_S (exact); ∫∫L ds dt = E_S/G (approximate) */
    return axis_value(&c->h->ky, y) * (c->approx ? es / g_term(c, dx / p[2], dy / p[2]) : es);
}

/* The filter-coordinate range whose rays from the point land in sensor range [lo, hi] along an axis. */
static void pt_preimage(const gtf *c, int axis, double lo, double hi, double *xlo, double *xhi)
{
    const double *p = c->src->u.point.p;
    const double centre = axis ? c->h->yn : c->h->xm, k = 1.0 + c->h->g.d / p[2];
    const double off = p[axis] * c->h->g.d / p[2] + centre;
    *xlo = (lo + off) / k, *xhi = (hi + off) / k;
}

static double pt_x(const void *ctx, double x)
{
    gtf c = *(const gtf *)ctx;
    c.x = x;
    const double wx = axis_value(&c.h->kx, x);
    if (wx == 0.0) {
        return 0.0;
    }
    double lo, hi;
    pt_preimage(&c, 1, c.r[2], c.r[3], &lo, &hi);
    fc_walk w = {.q = &c.h->quad,
                 .lo = fmax(lo, c.h->ky.lo),
                 .hi = fmin(hi, c.h->ky.hi),
                 .knots = &c.h->ky,
                 .f = pt_y,
                 .ctx = &c};
    return wx * walk_integrate(&w, 0.0);
}

double gt_filter_pixel(const fc_head_ctx *h, const fc_source *src, const double r[4], int approx)
{
    const gtf c = {h, src, r, approx, 0.0, 0.0, 0.0};
    const double area = (r[1] - r[0]) * (r[3] - r[2]);
    if (src->kind == FC_SOURCE_LIGHTFIELD) {
        return lf_filter_walk(&c, 0, lf_x) / area;
    }
    double lo, hi;
    pt_preimage(&c, 0, r[0], r[1], &lo, &hi);
    fc_walk w = {
        .q = &h->quad, .lo = fmax(lo, h->kx.lo), .hi = fmin(hi, h->kx.hi), .knots = &h->kx, .f = pt_x, .ctx = &c};
    return walk_integrate(&w, 0.0) / area;
}
