/* Reconstruction bases Φ, their dual (measurement) filters Φ′, and exact piecewise-polynomial integration.
 * SPDX-License-Identifier: MIT
 *
 * Everything here is on UNIT spacing: Φ_i(x) = Φ(x − i). On a grid of spacing h the project convention is
 * Φ_m(x) = Φ(x/h − m) and Φ′_m(x) = (1/h)·Φ′(x/h − m), so that ∫Φ′_m Φ_j dx = δ_mj (paper Eq. 3).
 * The mathematics (Gram sequences, the inverse-sequence dual and its truncation bound, the compact-dual KKT
 * problem and which duals exist at which supports) is derived in docs/bases.md.
 *
 * A 1D filter (basis or dual) is an fc_filter1d: a piecewise polynomial on UNIFORM knots, a plain value type
 * (no allocation, trivially copyable). Evaluation is O(1) (one floor, one Horner) so the forward model can call
 * fc_filter_eval() inside its integration loops; fc_filter_breakpoints() returns the knots so that an integral
 * over each polynomial piece can be done exactly (fc_gauss_legendre()).
 */
#ifndef FILTERCAM_BASIS_H
#define FILTERCAM_BASIS_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Highest polynomial degree a filter piece may have. */
#define FC_FILTER_MAX_DEGREE 5
/** Largest number of polynomial pieces of one filter (enough for every dual at tolerance ≥ 1e-16). */
#define FC_FILTER_MAX_PIECES 512
/** Largest number of expansion coefficients reported in fc_dual_info. */
#define FC_DUAL_MAX_COEFS    256

/** The reconstruction bases (unit spacing, centred on 0, symmetric). */
typedef enum fc_basis_kind {
    FC_BASIS_BOX = 0,  /**< 1 on [−½, ½) — B-spline of degree 0; self-dual; interpolating */
    FC_BASIS_HAT = 1,  /**< 1 − |x| on [−1, 1] — linear B-spline; interpolating */
    FC_BASIS_BELL = 2, /**< 1 − 2x² (|x| ≤ ½), 2(1 − |x|)² (½ < |x| ≤ 1): the piecewise-quadratic C¹ "bell"
                                of Goesele et al. 2003; interpolating, partition of unity, knots at ½ */
    FC_BASIS_BSPLINE2 = 3, /**< quadratic B-spline on [−3/2, 3/2]; NOT interpolating (Φ(0) = ¾, Φ(±1) = ⅛) */
    FC_BASIS_BSPLINE3 = 4, /**< cubic B-spline on [−2, 2]; NOT interpolating (Φ(0) = ⅔, Φ(±1) = ⅙) */
    FC_BASIS_COUNT_        /**< number of bases (not a basis) */
} fc_basis_kind;

/** A piecewise polynomial on uniform knots x0 + p·step, p = 0..npieces; zero outside [x0, x0 + npieces·step).
 *  Piece p is Σ_k coef[p][k]·u^k with the local variable u = (x − x0)/step − p ∈ [0, 1). Pieces are half-open
 *  [left, right), so a function with jumps (the box) is right-continuous and shifts of it sum to exactly 1. */
typedef struct fc_filter1d {
    double x0;       /**< left end of the support */
    double step;     /**< knot spacing (> 0) */
    int32_t npieces; /**< number of pieces, 1..FC_FILTER_MAX_PIECES */
    int32_t degree;  /**< polynomial degree of every piece, 0..FC_FILTER_MAX_DEGREE */
    double coef[FC_FILTER_MAX_PIECES][FC_FILTER_MAX_DEGREE + 1]; /**< power coefficients in u, per piece */
} fc_filter1d;

/** Which dual filter Φ′ to construct (Eq. 3: ∫Φ′(x)·Φ(x − j) dx = δ_j0 for every integer j). */
typedef enum fc_dual_kind {
    FC_DUAL_EXACT = 0,  /**< the biorthogonal dual in the span of the basis shifts, Φ′ = Σ_k c_k Φ(x − k) with
                              c = inverse of the Gram sequence; infinite support unless Φ is orthonormal (box),
                              truncated at |k| ≤ K with a proven bound on the biorthogonality error ≤ tolerance */
    FC_DUAL_COMPACT = 1 /**< a dual supported in [−half_width, half_width]: a spline of degree gen_degree on knots
                              −half_width + j/refine, satisfying Eq. 3 for all shifts exactly (a linear system),
                              chosen by `objective` among all such splines (KKT solve) */
} fc_dual_kind;

/** What a compact dual minimises among all splines of its space that satisfy Eq. 3. */
typedef enum fc_dual_objective {
    FC_DUAL_MIN_L2 = 0, /**< minimise ∫Φ′(x)² dx (minimum-norm dual: least noise gain) */
    FC_DUAL_SMOOTH = 1  /**< minimise ∫(Φ′^(m))² dx with m = min(gen_degree, 2): the curvature energy for
                                degree ≥ 2, the slope energy for degree 1; for degree 0 (piecewise constant) the
                                sum of squared jumps, including the jumps from and to 0 at both ends */
} fc_dual_objective;

/** Parameters of fc_dual_design(). Zero-initialise, then set the fields of the chosen kind. */
typedef struct fc_dual_spec {
    fc_dual_kind kind;
    double tolerance;            /**< EXACT: required bound on max_j |∫Φ′Φ_j − δ_j| (e.g. 1e-13; > 0) */
    double half_width;           /**< COMPACT: support is [−half_width, half_width]; 2·half_width·refine must
                                       be an integer (the support ends are knots) */
    int32_t gen_degree;          /**< COMPACT: spline degree of Φ′, 0..FC_FILTER_MAX_DEGREE (C^(degree−1)) */
    int32_t refine;              /**< COMPACT: knots per unit length (≥ 1); knot spacing 1/refine */
    fc_dual_objective objective; /**< COMPACT: which admissible dual to pick */
} fc_dual_spec;

/** What fc_dual_design() found, for reports and the truncation bound. */
typedef struct fc_dual_info {
    double biorth_bound; /**< EXACT: proven bound on max_j |∫Φ′Φ_j − δ_j| (truncation only, before rounding);
                                 COMPACT: max residual of the linear constraints as solved (rounding level) */
    double decay;        /**< EXACT: ρ = largest |root| < 1 of the Gram symbol, |c_k| ≤ gamma·ρ^|k|; else 0 */
    double gamma;        /**< EXACT: Σ_i |γ_i| of c_k = Σ_i γ_i z_i^|k| (the constant of the decay bound) */
    int32_t truncation;  /**< EXACT: K (coefficients kept for |k| ≤ K) */
    int32_t ncoef;       /**< number of expansion coefficients in coef[] */
    double coef_origin;  /**< EXACT: 0, coef[i] multiplies Φ(x − (i − K)); COMPACT: centre of the first
                                 generator B-spline, coef[i] multiplies β(refine·(x − coef_origin) − i) */
    double coef[FC_DUAL_MAX_COEFS];
    double l2_norm; /**< (∫Φ′²)^½ — the noise gain of the filter relative to the box */
    double l1_norm; /**< ∫|Φ′| — light-efficiency-related: the positive + negative area */
} fc_dual_info;

/** Write the basis Φ of `kind` (unit spacing) into *out. */
FC_API fc_result fc_basis_filter(fc_basis_kind kind, fc_filter1d *out);

/** Short lower-case name of a basis ("box", "hat", "bell", "bspline2", "bspline3"); NULL for an invalid kind. */
FC_API const char *fc_basis_name(fc_basis_kind kind);

/** Parse a name as returned by fc_basis_name() into *kind; FC_ERR_INVALID_ARGUMENT if unknown. */
FC_API fc_result fc_basis_from_name(const char *name, fc_basis_kind *kind);

/** Whether Φ(j) = δ_j0 at the integers (box, hat, bell: yes; B-splines of degree ≥ 2: no) into *interpolating. */
FC_API fc_result fc_basis_is_interpolating(fc_basis_kind kind, int *interpolating);

/** Write the centred B-spline of degree `degree` (0..FC_FILTER_MAX_DEGREE) on unit knots into *out. */
FC_API fc_result fc_bspline_filter(int32_t degree, fc_filter1d *out);

/** Evaluate f at x: O(1), branch-light, no checks beyond the support test (f must be valid — see
 *  fc_filter_validate()). Returns 0 outside [x0, x0 + npieces·step). The one function that returns a value,
 *  not an fc_result, because it sits in the forward model's innermost loops. */
FC_API double fc_filter_eval(const fc_filter1d *f, double x);

/** Evaluate f at n points: out[i·out_stride] = f(x[i·x_stride]) (strides in elements, ≥ 1). */
FC_API fc_result fc_filter_eval_n(const fc_filter1d *f, const double *x, int64_t x_stride, size_t n, double *out,
                                  int64_t out_stride);

/** Check that f is well formed (finite fields, step > 0, counts in range) — FC_ERR_INVALID_ARGUMENT if not. */
FC_API fc_result fc_filter_validate(const fc_filter1d *f);

/** Support [*lo, *hi) of f (the piece range; f may vanish on a sub-range). */
FC_API fc_result fc_filter_support(const fc_filter1d *f, double *lo, double *hi);

/** The npieces + 1 knots of f, ascending, into out[0..cap); *n receives npieces + 1 even when it exceeds cap
 *  (then FC_ERR_CAPACITY and nothing beyond cap is written). f is one polynomial between consecutive knots. */
FC_API fc_result fc_filter_breakpoints(const fc_filter1d *f, double *out, size_t cap, size_t *n);

/** ∫ f(x)·g(x − shift) dx, exact up to rounding (Gauss–Legendre of sufficient order on every interval between
 *  the merged knots of f and of g shifted by `shift`), into *out. */
FC_API fc_result fc_filter_integrate_product(const fc_filter1d *f, const fc_filter1d *g, double shift, double *out);

/** ∫ f(x) dx (exact) into *out. */
FC_API fc_result fc_filter_integral(const fc_filter1d *f, double *out);

/** n-point Gauss–Legendre rule on [−1, 1] (1 ≤ n ≤ 64): nodes ascending into nodes[0..n), weights into
 *  weights[0..n). Exact for polynomials of degree ≤ 2n − 1; nodes/weights accurate to a few ulp. */
FC_API fc_result fc_gauss_legendre(int32_t n, double *nodes, double *weights);

/** Construct a dual Φ′ of basis `kind` as specified; *info (may be NULL) receives the coefficients and bounds.
 *  FC_ERR_NO_SOLUTION if no compact dual exists in the requested spline space (then *dual is untouched and
 *  info->biorth_bound holds the least-squares residual); FC_ERR_CAPACITY if the result needs more than
 *  FC_FILTER_MAX_PIECES pieces or FC_DUAL_MAX_COEFS coefficients. */
FC_API fc_result fc_dual_design(fc_basis_kind kind, const fc_dual_spec *spec, fc_filter1d *dual, fc_dual_info *info);

/** The default dual used when a caller does not choose one: box → box; hat, bell, B-splines → the exact dual in
 *  the span truncated at tolerance 1e-13. Writes *spec. */
FC_API fc_result fc_dual_default_spec(fc_basis_kind kind, fc_dual_spec *spec);

/** Measured biorthogonality of a pair: *max_err = max over all integer shifts j with overlapping supports of
 *  |∫dual(x)·basis(x − j) dx − δ_j0| (exact quadrature). */
FC_API fc_result fc_biorth_error(const fc_filter1d *basis, const fc_filter1d *dual, double *max_err);

/** The Gram (autocorrelation) sequence a_k = ∫Φ(x)Φ(x − k) dx for k = 0..cap−1 of basis `kind` into out;
 *  *n receives the number of non-zero terms (k ≥ 0), FC_ERR_CAPACITY if cap < *n. */
FC_API fc_result fc_basis_gram(fc_basis_kind kind, double *out, size_t cap, size_t *n);

#ifdef __cplusplus
}
#endif
#endif
