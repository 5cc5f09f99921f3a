/* Piecewise Gauss–Legendre walks between breaks, and the 2D integral over a ray family with exact slices.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>

#include "optics/integrate.h"

/* Stack capacity for the boundary u-breaks of one family integral. */
#define UBREAK_CAP 2048

fc_result quad_init(fc_quad *q, int32_t n, double tol, int32_t max_depth)
{
    if (n < 1 || n > FC_QUAD_MAX_ORDER || !(tol >= 0.0) || max_depth < 0 || max_depth > 40) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    q->n = n;
    q->tol = tol;
    q->max_depth = max_depth;
    return fc_gauss_legendre(n, q->x, q->w);
}

void axis_filter(fc_axis_w *a, const fc_filter1d *f, double centre, double h, double scale)
{
    a->f = f;
    a->centre = centre;
    a->h = h;
    a->scale = scale;
    a->lo = centre + h * f->x0;
    a->hi = centre + h * (f->x0 + f->npieces * f->step);
    a->inv_span = 1.0 / (h * f->step);
}

void axis_box(fc_axis_w *a, double lo, double hi, double scale)
{
    a->f = NULL;
    a->centre = 0.0;
    a->h = 1.0;
    a->scale = scale;
    a->lo = lo;
    a->hi = hi;
    a->inv_span = 0.0;
}

int32_t axis_piece(const fc_axis_w *a, double u)
{
    if (!a->f) {
        return 0;
    }
    const int32_t p = (int32_t)floor((u - a->lo) * a->inv_span);
    return p < 0 ? -1 : (p >= a->f->npieces ? -1 : p);
}

double axis_piece_value(const fc_axis_w *a, int32_t piece, double u)
{
    if (!a->f) {
        return a->scale;
    }
    if (piece < 0) {
        return 0.0;
    }
    const double t = (u - a->lo) * a->inv_span - piece; /* local variable of the piece, ∈ [0, 1] */
    return a->scale * piece_poly(a->f, piece, t);
}

double axis_next_knot(const fc_axis_w *a, double u)
{
    if (!a || !a->f) {
        return INFINITY;
    }
    const fc_filter1d *f = a->f;
    const double span = a->h * f->step;
    double p = floor((u - a->lo) * a->inv_span); /* within one of the last knot ≤ u: the loop takes the first > u */
    if (p < 0.0) {
        p = 0.0;
    }
    for (int k = 0; k < 3; ++k, p += 1.0) {
        if (p > f->npieces) {
            return INFINITY;
        }
        const double x = a->lo + p * span;
        if (x > u) {
            return x;
        }
    }
    return INFINITY;
}

static int cmp_double(const void *x, const void *y)
{
    const double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

void brk_sort(double *br, size_t n)
{
    qsort(br, n, sizeof br[0], cmp_double);
}

/* Gauss–Legendre of f over [a, b]; sa / sb: f behaves like √(u − a) / √(b − u) there (u = a + (b − a)τ²). */
static double rule(const fc_walk *w, double a, double b, int sa, int sb)
{
    if (sa && sb) {
        const double m = 0.5 * (a + b);
        return rule(w, a, m, 1, 0) + rule(w, m, b, 0, 1);
    }
    const fc_quad *q = w->q;
    double sum = 0.0;
    for (int32_t i = 0; i < q->n; ++i) {
        double u, jac;
        if (sa || sb) {
            const double tau = 0.5 * (1.0 + q->x[i]);
            u = sa ? a + (b - a) * tau * tau : b - (b - a) * tau * tau;
            jac = (b - a) * tau; /* du = 2(b − a)τ dτ, dτ = ½ dx */
        } else {
            u = 0.5 * (a + b) + 0.5 * (b - a) * q->x[i];
            jac = 0.5 * (b - a);
        }
        sum += q->w[i] * jac * w->f(w->ctx, u);
    }
    return sum;
}

/* The rule on [a, b] graded toward square-root points pl < a and pr > b (±∞: none): pieces whose length equals
 * their distance to the point, so that Gauss–Legendre converges at a fixed geometric rate on each. */
static double graded(const fc_walk *w, double a, double b, int sa, int sb, double pl, double pr)
{
    const double len = b - a;
    if (!sa && a - pl < 0.5 * len) {
        const double m = a + fmax(a - pl, 1e-9 * len);
        return rule(w, a, m, 0, 0) + graded(w, m, b, 0, sb, pl, pr);
    }
    if (!sb && pr - b < 0.5 * len) {
        const double m = b - fmax(pr - b, 1e-9 * len);
        return graded(w, a, m, sa, 0, pl, pr) + rule(w, m, b, 0, 0);
    }
    return rule(w, a, b, sa, sb);
}

/* Bisection of [a, b] until the halves agree with the whole to tol_abs. */
static double adaptive(const fc_walk *w, double a, double b, int sa, int sb, double pl, double pr, double whole,
                       double tol_abs, int depth)
{
    const double m = 0.5 * (a + b);
    const double l = graded(w, a, m, sa, 0, pl, pr), r = graded(w, m, b, 0, sb, pl, pr);
    if (depth >= w->q->max_depth || fabs(l + r - whole) <= tol_abs) {
        return l + r;
    }
    return adaptive(w, a, m, sa, 0, pl, pr, l, 0.5 * tol_abs, depth + 1) +
           adaptive(w, m, b, 0, sb, pl, pr, r, 0.5 * tol_abs, depth + 1);
}

static double walk_pass(const fc_walk *w, double tol_abs)
{
    double sum = 0.0, cur = w->lo;
    size_t ib = 0;
    while (cur < w->hi) {
        while (ib < w->nbr && w->br[ib] <= cur) {
            ++ib;
        }
        double nxt = fmin(axis_next_knot(w->knots, cur), w->hi);
        for (int i = 0; i < w->nlines; ++i) {
            nxt = fmin(nxt, lines_next(w->lines[i], cur));
        }
        if (ib < w->nbr && w->br[ib] < nxt) {
            nxt = w->br[ib];
        }
        /* square-root points: at an end (substitution) or the nearest ones outside (grading) */
        int sa = 0, sb = 0;
        double pl = -INFINITY, pr = INFINITY;
        for (int i = 0; i < w->nsing; ++i) {
            const double p = w->sing[i];
            if (p == cur) {
                sa = 1;
            } else if (p == nxt) {
                sb = 1;
            } else if (p < cur) {
                pl = fmax(pl, p);
            } else if (p > nxt) {
                pr = fmin(pr, p);
            }
        }
        const double whole = graded(w, cur, nxt, sa, sb, pl, pr);
        sum += tol_abs > 0.0 ? adaptive(w, cur, nxt, sa, sb, pl, pr, whole, tol_abs * (nxt - cur) / (w->hi - w->lo), 1)
                             : whole;
        cur = nxt;
    }
    return sum;
}

double walk_integrate(const fc_walk *w, double rel_tol)
{
    if (!(w->lo < w->hi)) {
        return 0.0;
    }
    const double plain = walk_pass(w, 0.0);
    if (!(rel_tol > 0.0) || w->q->max_depth < 1) {
        return plain;
    }
    return walk_pass(w, rel_tol * fmax(fabs(plain), 1e-300));
}

/* ---- the family integral ---- */

/* Filters with at most this many pieces along v get their weights at the nodes of whole pieces cached. */
#define CACHE_PIECES 64

typedef struct fam_ctx {
    const fc_slicer *sl;
    const fc_kernel *k;
    const fc_quad *q;
    int cached;                                 /* wv·(GL weight) at the nodes of every whole piece */
    double cv[CACHE_PIECES][FC_QUAD_MAX_ORDER]; /* node positions */
    double cw[CACHE_PIECES][FC_QUAD_MAX_ORDER]; /* GL weight × wv(node) */
} fam_ctx;

static void cache_pieces(fam_ctx *c)
{
    const fc_axis_w *kv = &c->k->kv;
    c->cached = kv->f && kv->f->npieces <= CACHE_PIECES;
    if (!c->cached) {
        return;
    }
    const double span = kv->h * kv->f->step;
    for (int32_t p = 0; p < kv->f->npieces; ++p) {
        const double lo = kv->lo + p * span, hi = kv->lo + (p + 1) * span; /* as axis_next_knot computes them */
        const double m = 0.5 * (lo + hi), r = 0.5 * (hi - lo);
        for (int32_t i = 0; i < c->q->n; ++i) {
            c->cv[p][i] = m + r * c->q->x[i];
            c->cw[p][i] = c->q->w[i] * axis_piece_value(kv, p, c->cv[p][i]);
        }
    }
}

/* ∫ wv(v)·G·L dv over the slice at u — the innermost loop: one polynomial piece of wv per segment (evaluated by
 * Horner on that piece), the constant radiance of Lambertian emitters hoisted. */
static double inner_integral(const fam_ctx *c, double u, const fc_slice *s)
{
    const fc_axis_w *kv = &c->k->kv;
    const double lo = fmax(s->vlo, kv->lo), hi = fmin(s->vhi, kv->hi);
    if (!(lo < hi)) {
        return 0.0;
    }
    const fc_fam *fam = &c->sl->fam;
    const double a = fam->ak * u + fam->a0, a2 = 1.0 + a * a, dd = c->k->d * c->k->d;
    const int use_g = c->k->use_g, constant = c->sl->constant;
    const fc_quad *q = c->q;
    double sum = 0.0, cur = lo;
    int cur_knot = lo == kv->lo; /* cur is a knot of kv */
    while (cur < hi) {
        const double knot = axis_next_knot(kv, cur);
        double nxt = fmin(knot, hi);
        for (int i = 0; i < s->nvlines; ++i) {
            nxt = fmin(nxt, lines_next(&s->vlines[i], cur));
        }
        const int nxt_knot = nxt == knot;
        const double m = 0.5 * (cur + nxt), r = 0.5 * (nxt - cur);
        const int32_t piece = axis_piece(kv, m);
        const int whole = c->cached && cur_knot && nxt_knot && piece >= 0;
        double part = 0.0;
        for (int32_t i = 0; i < q->n; ++i) {
            const double v = whole ? c->cv[piece][i] : m + r * q->x[i];
            double w = whole ? c->cw[piece][i] : q->w[i] * axis_piece_value(kv, piece, v);
            if (use_g) {
                const double b = fam->ak * v + fam->b0, t = a2 + b * b;
                w /= dd * t * t;
            }
            part += constant ? w : w * slicer_radiance(c->sl, s, v);
        }
        sum += r * part;
        cur = nxt;
        cur_knot = nxt_knot;
    }
    return constant ? sum * c->sl->value : sum;
}

static double outer_point(const void *ctx, double u)
{
    const fam_ctx *c = ctx;
    const double wu = axis_value(&c->k->ku, u);
    if (wu == 0.0) {
        return 0.0;
    }
    fc_slice s;
    slicer_slice(c->sl, u, &s);
    return wu * inner_integral(c, u, &s);
}

double integrate_family(const fc_slicer *sl, const fc_kernel *k, const fc_quad *q)
{
    if (!sl->visible) {
        return 0.0;
    }
    const double U0 = fmax(k->ku.lo, sl->ulo), U1 = fmin(k->ku.hi, sl->uhi);
    const double V0 = fmax(k->kv.lo, sl->vlo), V1 = fmin(k->kv.hi, sl->vhi);
    if (!(U0 < U1) || !(V0 < V1)) {
        return 0.0;
    }
    /* boundary breaks: extremes, corners, and crossings with the lines v = const where the v-weight is not
     * smooth (its knots and the ends of its range) inside the emitter's v-range */
    double vk[UBREAK_CAP / 4];
    size_t nvk = 0;
    if (k->kv.lo > sl->vlo) {
        vk[nvk++] = k->kv.lo;
    }
    for (double x = axis_next_knot(&k->kv, k->kv.lo); x < V1 && nvk + 1 < UBREAK_CAP / 4;
         x = axis_next_knot(&k->kv, x)) {
        if (x > V0) {
            vk[nvk++] = x;
        }
    }
    if (k->kv.hi < sl->vhi && (nvk == 0 || vk[nvk - 1] < k->kv.hi)) {
        vk[nvk++] = k->kv.hi;
    }
    double br[UBREAK_CAP];
    const size_t nb = slicer_ubreaks(sl, U0, U1, vk, nvk, br, UBREAK_CAP);
    brk_sort(br, nb);
    fam_ctx c; /* the cache arrays are filled by cache_pieces (no zeroing: 32 KB per call) */
    c.sl = sl, c.k = k, c.q = q;
    cache_pieces(&c);
    fc_walk w = {.q = q, .lo = U0, .hi = U1, .knots = &k->ku, .br = br, .nbr = nb, .f = outer_point, .ctx = &c};
    if (sl->sqrt_ends) {
        w.sing[0] = sl->ulo, w.sing[1] = sl->uhi, w.nsing = 2;
    }
    for (int i = 0; i < sl->nulines; ++i) {
        w.lines[w.nlines++] = &sl->ulines[i];
    }
    return walk_integrate(&w, q->tol);
}
