/* Ground truth for planar emitters, integrated over the EMITTER surface: for each emitter point P the pixel
 * integral of L(P→Q)·Φ′(crossing of PQ with S)·cosθ_P·cosθ_Q/|PQ|² over sensor points Q, split where the
 * crossing passes a filter knot; outer breaks where such a split meets a pixel edge (the "kink lines").
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/forward_internal.h"

#define GT_MAX_KINKS   512 /* non-vertical kink lines kept for the inner splits */
#define GT_MAX_PBREAKS 4096
#define GT_MAX_PAIRS   64 /* pairwise vertices are added only up to this many oblique kink lines */

typedef struct gte {
    const fc_head_ctx *h;
    const fc_source *src;
    const double *r; /* pixel rectangle, sensor-local */
    int approx;
    int point; /* the density at the sensor point (r[0], r[2]) instead of the pixel average */
    const fc_frame *f;
    double E1[3], E2[3]; /* P = c + p·E1 + q·E2 */
    double rad;          /* disk: radius (else 0) */
    fc_aff hp[4];        /* rectangle: hp(p, q) ≤ 0 */
    double plo, phi, qlo, qhi;
    fc_aff kink[GT_MAX_KINKS];
    size_t nk;
    double tex[2][2]; /* panel: α = tex[0][0]·p + tex[0][1]·q, β likewise */
    double lval;      /* constant radiance (disk, rectangle) */
} gte;

/* The point being integrated: emitter coordinates p (and q), P, its radiance, and the sensor s. */
typedef struct gte_pt {
    const gte *c;
    double p, P[3], lval, s;
} gte_pt;

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double integrand(const gte_pt *pt, double s, double t)
{
    const gte *c = pt->c;
    const fc_head_ctx *h = c->h;
    const double d = h->g.d, *P = pt->P;
    const double v[3] = {h->xm + s - P[0], h->yn + t - P[1], -d - P[2]};
    const double nv = dot3(c->f->n, v); /* |PQ|·cosθ_P */
    if (!(nv > 0.0)) {
        return 0.0;
    }
    const double r2 = dot3(v, v), pd = P[2] + d; /* pd = |PQ|·cosθ_Q */
    const double inv = 1.0 / (r2 * pd);          /* the one division: 1/r² = pd·inv, 1/pd = r²·inv */
    const double inv_r2 = pd * inv, inv_pd = r2 * inv;
    double l = pt->lval;
    if (c->src->kind == FC_SOURCE_LED) {
        l = led_radiance_sq(c->src, nv * nv * inv_r2);
    }
    const double k = P[2] * inv_pd; /* PQ crosses S at P + (Q − P)·k */
    const double x = P[0] + v[0] * k, y = P[1] + v[1] * k;
    double val = l * head_filter_value(h, x, y) * nv * pd * inv_r2 * inv_r2; /* L·Φ′·cosθ_P·cosθ_Q/|PQ|² */
    if (c->approx) { /* dx dy = dω·cosθ_Q/G: divide by G of the ray's slopes */
        const double a = v[0] * inv_pd, b = v[1] * inv_pd, g = 1.0 + a * a + b * b;
        val *= d * d * g * g;
    }
    return val;
}

/* Filter knots along one axis as a level set of the crossing coordinate over sensor coordinate w. */
static void knot_lines(const gte_pt *pt, int axis, fc_lines *l)
{
    const fc_head_ctx *h = pt->c->h;
    const fc_axis_w *kw = axis ? &h->ky : &h->kx;
    const double d = h->g.d, *P = pt->P, centre = axis ? h->yn : h->xm;
    l->pw = P[2] / (P[2] + d);
    l->p0 = (P[axis] * d + centre * P[2]) / (P[2] + d);
    l->qw = 0.0, l->q0 = 1.0;
    l->g0 = kw->lo;
    l->dg = kw->h * kw->f->step;
    l->kmax = kw->f->npieces;
}

static double pix_t(const void *ctx, double t)
{
    const gte_pt *pt = ctx;
    return integrand(pt, pt->s, t);
}

static double pix_s(const void *ctx, double s)
{
    gte_pt pt = *(const gte_pt *)ctx;
    pt.s = s;
    fc_lines l;
    knot_lines(&pt, 1, &l);
    fc_walk w = {
        .q = &pt.c->h->pix, .lo = pt.c->r[2], .hi = pt.c->r[3], .lines = {&l}, .nlines = 1, .f = pix_t, .ctx = &pt};
    return walk_integrate(&w, 0.0);
}

/* Chord of the region at p: [*lo, *hi]. */
static void chord(const gte *c, double p, double *lo, double *hi)
{
    if (c->rad > 0.0) {
        const double h2 = c->rad * c->rad - p * p;
        *hi = h2 > 0.0 ? sqrt(h2) : 0.0;
        *lo = -*hi;
        return;
    }
    *lo = -INFINITY, *hi = INFINITY;
    for (int k = 0; k < 4; ++k) {
        const double cc = c->hp[k].u * p + c->hp[k].c;
        if (c->hp[k].v > 0.0) {
            *hi = fmin(*hi, -cc / c->hp[k].v);
        } else if (c->hp[k].v < 0.0) {
            *lo = fmax(*lo, -cc / c->hp[k].v);
        } else if (cc > 0.0) {
            *lo = INFINITY;
        }
    }
}

static double emit_q(const void *ctx, double q)
{
    gte_pt pt = *(const gte_pt *)ctx;
    const gte *c = pt.c;
    for (int k = 0; k < 3; ++k) {
        pt.P[k] = c->f->c[k] + pt.p * c->E1[k] + q * c->E2[k];
    }
    if (c->src->kind == FC_SOURCE_PANEL) {
        pt.lval = panel_texture(c->src, c->tex[0][0] * pt.p + c->tex[0][1] * q, c->tex[1][0] * pt.p + c->tex[1][1] * q);
    }
    if (c->point) {
        return integrand(&pt, c->r[0], c->r[2]);
    }
    fc_lines l;
    knot_lines(&pt, 0, &l);
    fc_walk w = {.q = &c->h->pix, .lo = c->r[0], .hi = c->r[1], .lines = {&l}, .nlines = 1, .f = pix_s, .ctx = &pt};
    return walk_integrate(&w, 0.0);
}

/* A texel-line family of a panel axis over the coordinate q at fixed p (or over p when vertical). */
static int texel_family(const gte *c, int ax, int over_p, double p, fc_lines *l)
{
    if (c->src->kind != FC_SOURCE_PANEL || !panel_levels(c->src, ax, &l->g0, &l->dg, &l->kmax)) {
        return 0;
    }
    const double cp = c->tex[ax][0], cq = c->tex[ax][1];
    const int vertical = fabs(cq) <= 1e-13 * (fabs(cp) + fabs(cq));
    if (vertical != over_p) {
        return 0;
    }
    l->pw = over_p ? cp : cq;
    l->p0 = over_p ? 0.0 : cp * p;
    l->qw = 0.0, l->q0 = 1.0;
    return 1;
}

static double emit_p(const void *ctx, double p)
{
    const gte *c = ctx;
    const gte_pt pt = {.c = c, .p = p, .lval = c->lval};
    double lo, hi;
    chord(c, p, &lo, &hi);
    lo = fmax(lo, c->qlo), hi = fmin(hi, c->qhi);
    if (!(lo < hi)) {
        return 0.0;
    }
    double br[GT_MAX_KINKS];
    size_t nb = 0;
    for (size_t i = 0; i < c->nk; ++i) {
        const double q = -(c->kink[i].u * p + c->kink[i].c) / c->kink[i].v;
        if (q > lo && q < hi) {
            br[nb++] = q;
        }
    }
    brk_sort(br, nb);
    fc_lines tl[2];
    fc_walk w = {.q = &c->h->quad, .lo = lo, .hi = hi, .br = br, .nbr = nb, .f = emit_q, .ctx = &pt};
    for (int ax = 0; ax < 2; ++ax) {
        if (texel_family(c, ax, 0, p, &tl[w.nlines])) {
            w.lines[w.nlines] = &tl[w.nlines], ++w.nlines;
        }
    }
    return walk_integrate(&w, 0.0);
}

/* Emitter parameterisation and region. */
static void setup_region(gte *c)
{
    const fc_source *s = c->src;
    double hw = 0.0, hh = 0.0;
    c->rad = 0.0;
    if (s->kind == FC_SOURCE_DISK || s->kind == FC_SOURCE_LED) {
        c->f = s->kind == FC_SOURCE_DISK ? &s->u.disk.f : &s->u.led.f;
        c->rad = s->kind == FC_SOURCE_DISK ? s->u.disk.radius : s->u.led.radius;
    } else {
        c->f = s->kind == FC_SOURCE_RECT ? &s->u.rect.f : &s->u.panel.f;
        hw = s->kind == FC_SOURCE_RECT ? s->u.rect.half_w : s->u.panel.half_w;
        hh = s->kind == FC_SOURCE_RECT ? s->u.rect.half_h : s->u.panel.half_h;
    }
    const int parallel = fabs(c->f->n[2]) > 1.0 - 1e-12; /* world-aligned axes make every kink line axis-aligned */
    for (int k = 0; k < 3; ++k) {
        c->E1[k] = parallel ? (k == 0) : c->f->e1[k];
        c->E2[k] = parallel ? (k == 1) : c->f->e2[k];
    }
    const double ext = c->rad > 0.0 ? c->rad : hypot(hw, hh);
    c->plo = c->qlo = -ext, c->phi = c->qhi = ext;
    c->tex[0][0] = dot3(c->f->e1, c->E1), c->tex[0][1] = dot3(c->f->e1, c->E2);
    c->tex[1][0] = dot3(c->f->e2, c->E1), c->tex[1][1] = dot3(c->f->e2, c->E2);
    if (c->rad > 0.0) {
        return;
    }
    const double half[2] = {hw, hh};
    for (int ax = 0; ax < 2; ++ax) { /* ±(coordinate) − half ≤ 0 */
        c->hp[2 * ax] = (fc_aff){c->tex[ax][0], c->tex[ax][1], -half[ax]};
        c->hp[2 * ax + 1] = (fc_aff){-c->tex[ax][0], -c->tex[ax][1], -half[ax]};
    }
    c->plo = c->qlo = INFINITY, c->phi = c->qhi = -INFINITY;
    for (int i = 0; i < 4; ++i) { /* corners c ± hw·e1 ± hh·e2 in (p, q) */
        const double sa = (i & 1) ? hw : -hw, sb = (i & 2) ? hh : -hh;
        const double p = sa * c->tex[0][0] + sb * c->tex[1][0], q = sa * c->tex[0][1] + sb * c->tex[1][1];
        c->plo = fmin(c->plo, p), c->phi = fmax(c->phi, p), c->qlo = fmin(c->qlo, q), c->qhi = fmax(c->qhi, q);
    }
}

/* Shrink the (p, q) box to the emitter points seen from the pixel through the filter's support: the rays from the
 * pixel's corners through the support's corners bound it (the hit point is monotone in each coordinate). */
static void clip_to_view(gte *c)
{
    const fc_head_ctx *h = c->h;
    const double *n = c->f->n, *cc = c->f->c;
    double plo = INFINITY, phi = -INFINITY, qlo = INFINITY, qhi = -INFINITY;
    for (int i = 0; i < 16; ++i) {
        const double q[3] = {h->xm + c->r[(i & 1)], h->yn + c->r[2 + ((i >> 1) & 1)], -h->g.d};
        const double f[3] = {(i & 4) ? h->kx.hi : h->kx.lo, (i & 8) ? h->ky.hi : h->ky.lo, 0.0};
        const double v[3] = {f[0] - q[0], f[1] - q[1], f[2] - q[2]}, w[3] = {cc[0] - q[0], cc[1] - q[1], cc[2] - q[2]};
        const double den = dot3(n, v), lam = dot3(n, w) / den;
        if (!(den != 0.0) || !(lam > 1.0)) {
            return; /* a corner ray misses the emitter plane: keep the full box */
        }
        const double pr[3] = {q[0] + lam * v[0] - cc[0], q[1] + lam * v[1] - cc[1], q[2] + lam * v[2] - cc[2]};
        const double p = dot3(pr, c->E1), qq = dot3(pr, c->E2);
        plo = fmin(plo, p), phi = fmax(phi, p), qlo = fmin(qlo, qq), qhi = fmax(qhi, qq);
    }
    c->plo = fmax(c->plo, plo), c->phi = fmin(c->phi, phi);
    c->qlo = fmax(c->qlo, qlo), c->qhi = fmin(c->qhi, qhi);
}

static void add_break(double *br, size_t *n, const gte *c, double p)
{
    if (p > c->plo && p < c->phi && *n < GT_MAX_PBREAKS) {
        br[(*n)++] = p;
    }
}

/* Where the line F = 0 (F.v ≠ 0) meets the region boundary: p-breaks. */
static void boundary_crossings(const gte *c, fc_aff F, double *br, size_t *n)
{
    const double m = -F.u / F.v, k0 = -F.c / F.v; /* q = m·p + k0 */
    if (c->rad > 0.0) {
        const double A = 1.0 + m * m, B = m * k0, C = k0 * k0 - c->rad * c->rad, disc = B * B - A * C;
        if (disc > 0.0) {
            add_break(br, n, c, (-B - sqrt(disc)) / A), add_break(br, n, c, (-B + sqrt(disc)) / A);
        }
        return;
    }
    for (int k = 0; k < 4; ++k) {
        const fc_aff e = c->hp[k]; /* e.u p + e.v (m p + k0) + e.c = 0 */
        const double den = e.u + e.v * m;
        if (den != 0.0) {
            add_break(br, n, c, -(e.v * k0 + e.c) / den);
        }
    }
}

/* p of the texel-grid vertices when the texel lines are oblique in (p, q). */
static void panel_vertices(const gte *c, double *br, size_t *nb)
{
    const int oblique = (c->tex[0][0] != 0.0 && c->tex[0][1] != 0.0) || (c->tex[1][0] != 0.0 && c->tex[1][1] != 0.0);
    const int32_t na = panel_grid_count(c->src, 0), nq = panel_grid_count(c->src, 1);
    if (!oblique || (int64_t)na * nq > PANEL_MAX_VERTICES) {
        return;
    }
    for (int32_t i = 0; i < na; ++i) {
        for (int32_t j = 0; j < nq; ++j) {
            add_break(br, nb, c,
                      panel_grid_level(c->src, 0, i) * c->tex[0][0] + panel_grid_level(c->src, 1, j) * c->tex[1][0]);
        }
    }
}

/* Kink lines of one filter axis: every knot seen through both pixel edges. */
static void kink_lines(gte *c, int axis, double *br, size_t *nb)
{
    const fc_head_ctx *h = c->h;
    const fc_axis_w *kw = axis ? &h->ky : &h->kx;
    const double d = h->g.d, *cc = c->f->c, centre = axis ? h->yn : h->xm;
    const double edge[2] = {centre + (axis ? c->r[2] : c->r[0]), centre + (axis ? c->r[3] : c->r[1])};
    for (int32_t p = 0; p <= kw->f->npieces; ++p) {
        const double xk = kw->lo + p * kw->h * kw->f->step;
        for (int e = 0; e < 2 - c->point;
             ++e) { /* a point's two "edges" coincide */ /* P_axis·d + (edge − x_k)·P_z − x_k·d = 0 */
            const double w = edge[e] - xk;
            const fc_aff F = {c->E1[axis] * d + w * c->E1[2], c->E2[axis] * d + w * c->E2[2],
                              cc[axis] * d + w * cc[2] - xk * d};
            double lo = INFINITY, hi = -INFINITY; /* does it cross the bounding box? */
            for (int i = 0; i < 4; ++i) {
                const double val = aff_eval(F, (i & 1) ? c->phi : c->plo, (i & 2) ? c->qhi : c->qlo);
                lo = fmin(lo, val), hi = fmax(hi, val);
            }
            if (!(lo < 0.0 && hi > 0.0)) {
                continue;
            }
            if (fabs(F.v) <= 1e-13 * (fabs(F.u) + fabs(F.v))) {
                add_break(br, nb, c, -F.c / F.u);
            } else if (c->nk < GT_MAX_KINKS) {
                c->kink[c->nk++] = F;
                boundary_crossings(c, F, br, nb);
            }
        }
    }
}

/* The integral over the emitter of the pixel average over r (point: of the density at the sensor point r[0], r[2]). */
static double gt_emitter(const fc_head_ctx *h, const fc_source *src, const double r[4], int approx, int point)
{
    gte c; /* not zero-initialised: its kink table is 12 KB, and this runs once per point of an image */
    c.h = h, c.src = src, c.r = r, c.approx = approx, c.point = point, c.nk = 0;
    setup_region(&c);
    clip_to_view(&c);
    if (!(c.plo < c.phi) || !(c.qlo < c.qhi)) {
        return 0.0;
    }
    c.lval = src->kind == FC_SOURCE_DISK   ? src->u.disk.radiance
             : src->kind == FC_SOURCE_RECT ? src->u.rect.radiance
                                           : 0.0;
    double br[GT_MAX_PBREAKS];
    size_t nb = 0;
    if (c.rad == 0.0) {
        for (int i = 0; i < 4; ++i) { /* rectangle corners */
            const double sa = (i & 1) ? 1.0 : -1.0, sb = (i & 2) ? 1.0 : -1.0;
            const double hw = -c.hp[1].c, hh = -c.hp[3].c;
            add_break(br, &nb, &c, sa * hw * c.tex[0][0] + sb * hh * c.tex[1][0]);
        }
    }
    if (src->kind == FC_SOURCE_PANEL) {
        panel_vertices(&c, br, &nb);
    }
    kink_lines(&c, 0, br, &nb);
    kink_lines(&c, 1, br, &nb);
    if (c.nk <= GT_MAX_PAIRS) {
        for (size_t i = 0; i < c.nk; ++i) {
            for (size_t j = i + 1; j < c.nk; ++j) { /* vertices of oblique kink lines */
                const fc_aff a = c.kink[i], b = c.kink[j];
                const double det = a.u * b.v - a.v * b.u;
                if (det != 0.0) {
                    add_break(br, &nb, &c, (a.v * b.c - a.c * b.v) / det);
                }
            }
        }
    }
    brk_sort(br, nb);
    fc_lines tl[2];
    fc_walk w = {.q = &h->quad, .lo = c.plo, .hi = c.phi, .br = br, .nbr = nb, .f = emit_p, .ctx = &c};
    if (c.rad > 0.0) {
        w.sing[0] = -c.rad, w.sing[1] = c.rad, w.nsing = 2; /* the chord vanishes like √ there */
    }
    for (int ax = 0; ax < 2; ++ax) {
        if (texel_family(&c, ax, 1, 0.0, &tl[w.nlines])) {
            w.lines[w.nlines] = &tl[w.nlines], ++w.nlines;
        }
    }
    const double v = walk_integrate(&w, h->quad.tol);
    return point ? v : v / ((r[1] - r[0]) * (r[3] - r[2]));
}

double gt_emitter_pixel(const fc_head_ctx *h, const fc_source *src, const double r[4], int approx)
{
    return gt_emitter(h, src, r, approx, 0);
}

double gt_emitter_point(const fc_head_ctx *h, const fc_source *src, double s, double t, int approx)
{
    const double r[4] = {s, s, t, t};
    return gt_emitter(h, src, r, approx, 1);
}
