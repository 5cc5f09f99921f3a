/* Piecewise Gauss–Legendre integration between breaks, and the 2D integral over a ray family.
 * SPDX-License-Identifier: MIT
 *
 * walk_integrate(): ∫ f over [lo, hi] as a sum of Gauss–Legendre rules on the intervals between all breaks — the
 * knots of an axis weight, a sorted list of explicit breaks, and up to WALK_MAX_LINES level-set families
 * (fc_lines) — with a square-root substitution at the integrand's square-root points, intervals graded
 * geometrically toward such points lying just outside them, and optional adaptive bisection.
 *
 * integrate_family(): ∫∫ wu(u)·wv(v)·[G(a(u), b(v))]·L(ray(u, v)) du dv over a ray family: an outer walk in u
 * (the weight's knots, the slicer's u-breaks and vertical lines; √ at the extremes of curved emitters) of an inner
 * walk in v over the exact slice (the weight's knots and the slicer's v-lines). The adaptive bisection in u
 * catches kinks the slicer does not report (texel corners of rotated or tilted panels). docs/forward-model.md §5.
 */
#ifndef FILTERCAM_OPTICS_INTEGRATE_H
#define FILTERCAM_OPTICS_INTEGRATE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "filtercam/basis.h"
#include "optics/source_internal.h"

/** Highest Gauss–Legendre order per piece. */
#define FC_QUAD_MAX_ORDER 32
/** Most level-set families one walk merges. */
#define WALK_MAX_LINES    4

/** Weight along one axis: scale·f((u − centre)/h) (scale alone if f is NULL), integrated over [lo, hi]. */
typedef struct fc_axis_w {
    const fc_filter1d *f;
    double centre, h, scale;
    double lo, hi;
    double inv_span; /**< 1/(h·step): u − lo times this is the piece index plus the local variable (box: 0) */
} fc_axis_w;

/** A Gauss–Legendre rule and the adaptive-refinement settings. */
typedef struct fc_quad {
    int32_t n;
    double x[FC_QUAD_MAX_ORDER], w[FC_QUAD_MAX_ORDER]; /**< on [−1, 1] */
    double tol;                                        /**< relative tolerance of adaptive bisection (0: off) */
    int32_t max_depth;                                 /**< bisection depth limit */
} fc_quad;

/** A 1D integrand. */
typedef double (*fc_fn1)(const void *ctx, double u);

/** One piecewise integral (see the file comment). Fields not needed may be zero / NULL. */
typedef struct fc_walk {
    const fc_quad *q;
    double lo, hi;
    const fc_axis_w *knots; /**< breaks at this weight's knots (NULL: none) */
    const double *br;       /**< explicit breaks, sorted ascending */
    size_t nbr;
    double sing[2]; /**< points (anywhere) where the integrand behaves like a square root */
    int nsing;
    const fc_lines *lines[WALK_MAX_LINES];
    int nlines;
    fc_fn1 f;
    const void *ctx;
} fc_walk;

/** The integrands' weights: per-axis filters or boxes, and whether G = 1/(d²(1 + a² + b²)²) multiplies. */
typedef struct fc_kernel {
    fc_axis_w ku, kv;
    int use_g;
    double d;
} fc_kernel;

/** Fill q with the n-point rule (1 ≤ n ≤ FC_QUAD_MAX_ORDER) and the refinement settings. */
fc_result quad_init(fc_quad *q, int32_t n, double tol, int32_t max_depth);

/** An axis weight covering the support of filter f placed at centre with spacing h, times scale. */
void axis_filter(fc_axis_w *a, const fc_filter1d *f, double centre, double h, double scale);

/** An axis weight `scale` on [lo, hi]. */
void axis_box(fc_axis_w *a, double lo, double hi, double scale);

/** Piece `piece` of f at its local variable t ∈ [0, 1] (Horner). */
static inline double piece_poly(const fc_filter1d *f, int32_t piece, double t)
{
    const double *c = f->coef[piece];
    double v = c[f->degree];
    for (int32_t k = f->degree - 1; k >= 0; --k) {
        v = v * t + c[k];
    }
    return v;
}

/** Value of an axis weight at u: the piece index and local variable from one multiplication (inline and without
 *  a division: it runs at every integrand node). */
static inline double axis_value(const fc_axis_w *a, double u)
{
    if (!a->f) {
        return a->scale;
    }
    const fc_filter1d *f = a->f;
    const double t = (u - a->lo) * a->inv_span;
    if (!(t >= 0.0)) {
        return 0.0; /* also NaN */
    }
    const double fp = floor(t);
    if (fp >= (double)f->npieces) {
        return 0.0;
    }
    return a->scale * piece_poly(f, (int32_t)fp, t - fp);
}

/** The polynomial piece of the axis weight containing u (−1 outside; 0 for a box weight). */
int32_t axis_piece(const fc_axis_w *a, double u);

/** The axis weight at u evaluated on piece `piece` (u within or at the ends of it): one Horner step chain. */
double axis_piece_value(const fc_axis_w *a, int32_t piece, double u);

/** The smallest knot of the axis weight > u (+INFINITY if none). */
double axis_next_knot(const fc_axis_w *a, double u);

/** Sort breaks ascending. */
void brk_sort(double *br, size_t n);

/** ∫ f over [w->lo, w->hi]; rel_tol > 0 refines every interval adaptively (w->q->max_depth) to rel_tol of the
 *  plain estimate's magnitude. */
double walk_integrate(const fc_walk *w, double rel_tol);

/** ∫∫ over the family of the slicer's source (never a sum or a point) with kernel k. */
double integrate_family(const fc_slicer *sl, const fc_kernel *k, const fc_quad *q);

#endif
