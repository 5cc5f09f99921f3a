/* Dual (measurement) filters Φ′ of a basis: the exact dual in the span (truncated, with a proven bound) and
 * compactly supported spline duals from a small KKT problem. Derivation: docs/bases.md.
 * SPDX-License-Identifier: MIT */
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filtercam/basis.h"
#include "optics/filter_internal.h"
#include "optics/linalg.h"

#define DUAL_MAX_REACH    16    /* Gram sequences longer than this are not supported */
#define DUAL_FEASIBLE_TOL 1e-10 /* a compact dual "exists" if the constraints are met to this */

fc_result fc_dual_default_spec(fc_basis_kind kind, fc_dual_spec *spec)
{
    if (!spec) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if ((int)kind < 0 || kind >= FC_BASIS_COUNT_) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memset(spec, 0, sizeof *spec);
    spec->kind = FC_DUAL_EXACT;
    spec->tolerance = 1e-13;
    return FC_OK;
}

/* Integer shifts j for which dual(x)·basis(x − j) overlap on positive measure: jlo..jhi. */
static void overlap_shifts(const fc_filter1d *dual, const fc_filter1d *basis, int32_t *jlo, int32_t *jhi)
{
    *jlo = (int32_t)floor(dual->x0 - filter_end(basis)) + 1;
    *jhi = (int32_t)ceil(filter_end(dual) - basis->x0) - 1;
}

fc_result fc_biorth_error(const fc_filter1d *basis, const fc_filter1d *dual, double *max_err)
{
    if (!max_err) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_filter_validate(basis);
    if (r == FC_OK) {
        r = fc_filter_validate(dual);
    }
    if (r != FC_OK) {
        return r;
    }
    int32_t jlo, jhi;
    overlap_shifts(dual, basis, &jlo, &jhi);
    double e = 0.0;
    for (int32_t j = jlo; j <= jhi; ++j) {
        e = fmax(e, fabs(filter_product_integral(dual, basis, (double)j) - (j == 0 ? 1.0 : 0.0)));
    }
    *max_err = e;
    return FC_OK;
}

/* ∫|p(u)| du over [0, 1) for one polynomial piece, exact: split at the real roots inside (0, 1). */
static double piece_abs_integral(const double *c, int deg)
{
    int d = deg;
    while (d > 0 && c[d] == 0.0) {
        --d;
    }
    double cuts[FC_FILTER_MAX_DEGREE + 2];
    int nc = 0;
    cuts[nc++] = 0.0;
    double complex z[FC_FILTER_MAX_DEGREE];
    if (d >= 1 && linalg_poly_roots(c, d, z) == 0) {
        for (int i = 0; i < d; ++i) {
            const double x = creal(z[i]);
            if (fabs(cimag(z[i])) < 1e-12 && x > 0.0 && x < 1.0) {
                cuts[nc++] = x;
            }
        }
    }
    cuts[nc++] = 1.0;
    for (int i = 1; i < nc; ++i) { /* insertion sort */
        for (int j = i; j > 0 && cuts[j] < cuts[j - 1]; --j) {
            double t = cuts[j];
            cuts[j] = cuts[j - 1];
            cuts[j - 1] = t;
        }
    }
    double s = 0.0;
    for (int i = 0; i + 1 < nc; ++i) {
        double a = 0.0, b = 0.0; /* antiderivative at both ends */
        for (int k = d; k >= 0; --k) {
            a = a * cuts[i] + c[k] / (double)(k + 1);
            b = b * cuts[i + 1] + c[k] / (double)(k + 1);
        }
        s += fabs(b * cuts[i + 1] - a * cuts[i]);
    }
    return s;
}

static void fill_norms(const fc_filter1d *f, fc_dual_info *info)
{
    info->l2_norm = sqrt(filter_product_integral(f, f, 0.0));
    double l1 = 0.0;
    for (int32_t p = 0; p < f->npieces; ++p) {
        l1 += piece_abs_integral(f->coef[p], f->degree);
    }
    info->l1_norm = l1 * f->step;
}

/* Coefficients c_k of the inverse of the symmetric Gram sequence a (a_0..a_w), c_k = Σ γ_i z_i^|k|. */
static fc_result inverse_sequence(const double *a, int32_t w, double complex *z, double complex *gamma)
{
    double poly[2 * DUAL_MAX_REACH + 1];
    double complex roots[2 * DUAL_MAX_REACH];
    for (int32_t i = 0; i <= 2 * w; ++i) {
        poly[i] = a[abs(i - w)];
    }
    if (linalg_poly_roots(poly, 2 * w, roots) != 0) {
        return FC_ERR_NUMERICAL;
    }
    int32_t n = 0;
    for (int32_t i = 0; i < 2 * w; ++i) {
        if (cabs(roots[i]) < 1.0 - 1e-12) {
            if (n == w) {
                return FC_ERR_NUMERICAL;
            }
            z[n++] = roots[i];
        }
    }
    if (n != w) {
        return FC_ERR_NUMERICAL; /* a root on the unit circle: not a Riesz basis */
    }
    double complex m[DUAL_MAX_REACH * DUAL_MAX_REACH];
    for (int32_t j = 0; j < w; ++j) {
        for (int32_t i = 0; i < w; ++i) {
            double complex s = 0.0;
            for (int32_t k = -w; k <= w; ++k) {
                s += a[abs(k)] * cpow(z[i], (double)abs(j - k));
            }
            m[j * w + i] = s;
        }
        gamma[j] = j == 0 ? 1.0 : 0.0;
    }
    return linalg_csolve(m, w, gamma) == 0 ? FC_OK : FC_ERR_NUMERICAL;
}

static fc_result dual_exact(const fc_filter1d *phi, double tol, fc_filter1d *dual, fc_dual_info *info)
{
    if (!(tol > 0.0) || !isfinite(tol)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int32_t w = filter_overlap_reach(phi, phi);
    if (w > DUAL_MAX_REACH) {
        return FC_ERR_UNSUPPORTED;
    }
    double a[DUAL_MAX_REACH + 1], a1 = 0.0;
    for (int32_t k = 0; k <= w; ++k) {
        a[k] = filter_product_integral(phi, phi, (double)k);
        a1 += (k ? 2.0 : 1.0) * fabs(a[k]);
    }
    double complex z[DUAL_MAX_REACH], gamma[DUAL_MAX_REACH];
    int32_t trunc = 0;
    double rho = 0.0, gsum = 0.0;
    if (w > 0) {
        fc_result r = inverse_sequence(a, w, z, gamma);
        if (r != FC_OK) {
            return r;
        }
        for (int32_t i = 0; i < w; ++i) {
            rho = fmax(rho, cabs(z[i]));
            gsum += cabs(gamma[i]);
        }
        /* max_j |e_j| ≤ ‖a‖₁·Γ·ρ^(K+1) (docs/bases.md); smallest K meeting tol */
        const double need = log(tol / (a1 * gsum)) / log(rho) - 1.0;
        trunc = need > 0.0 ? (int32_t)ceil(need) : 0;
        if (trunc > (FC_DUAL_MAX_COEFS - 1) / 2) {
            return FC_ERR_CAPACITY;
        }
    }
    const double spp_d = 1.0 / phi->step;
    const int32_t spp = (int32_t)lround(spp_d);
    if (fabs(spp_d - (double)spp) > 1e-12 || spp < 1) {
        return FC_ERR_UNSUPPORTED; /* knots must fall on shifts */
    }
    const int64_t npieces = (int64_t)phi->npieces + 2 * (int64_t)trunc * spp;
    if (npieces > FC_FILTER_MAX_PIECES) {
        return FC_ERR_CAPACITY;
    }
    double c[FC_DUAL_MAX_COEFS];
    for (int32_t k = -trunc; k <= trunc; ++k) {
        double complex s = 0.0;
        for (int32_t i = 0; i < w; ++i) {
            s += gamma[i] * cpow(z[i], (double)abs(k));
        }
        c[k + trunc] = w > 0 ? creal(s) : 1.0 / a[0];
    }
    filter_clear(dual);
    dual->x0 = phi->x0 - (double)trunc;
    dual->step = phi->step;
    dual->degree = phi->degree;
    dual->npieces = (int32_t)npieces;
    for (int32_t k = 0; k <= 2 * trunc; ++k) {
        for (int32_t p = 0; p < phi->npieces; ++p) {
            for (int32_t e = 0; e <= phi->degree; ++e) {
                dual->coef[k * spp + p][e] += c[k] * phi->coef[p][e];
            }
        }
    }
    if (info) {
        memset(info, 0, sizeof *info);
        info->biorth_bound = w > 0 ? a1 * gsum * pow(rho, (double)(trunc + 1)) : 0.0;
        info->decay = rho;
        info->gamma = w > 0 ? gsum : fabs(c[0]);
        info->truncation = trunc;
        info->ncoef = 2 * trunc + 1;
        info->coef_origin = 0.0;
        memcpy(info->coef, c, sizeof(double) * (size_t)info->ncoef);
        fill_norms(dual, info);
    }
    return FC_OK;
}

/* The objective matrix Q (n×n) of a compact dual spanned by the generator B-splines gens[0..n). */
static void objective_matrix(const fc_filter1d *gens, int32_t n, fc_dual_objective obj, double *q)
{
    const int32_t r = gens[0].degree;
    if (obj == FC_DUAL_SMOOTH && r == 0) { /* squared jumps incl. the ends: tridiagonal (2, −1) */
        for (int32_t i = 0; i < n * n; ++i) {
            q[i] = 0.0;
        }
        for (int32_t i = 0; i < n; ++i) {
            q[i * n + i] = 2.0;
            if (i + 1 < n) {
                q[i * n + i + 1] = q[(i + 1) * n + i] = -1.0;
            }
        }
        return;
    }
    const int m = obj == FC_DUAL_SMOOTH ? (r < 2 ? r : 2) : 0;
    fc_filter1d di, dj;
    for (int32_t i = 0; i < n; ++i) {
        filter_derivative(&gens[i], m, &di);
        for (int32_t j = i; j < n; ++j) {
            filter_derivative(&gens[j], m, &dj);
            q[i * n + j] = q[j * n + i] = filter_product_integral(&di, &dj, 0.0);
        }
    }
}

/* min cᵀQc subject to B·c = rhs (B: m×n; q holds the Cholesky factor L of Q): c = L⁻ᵀAᵀz with A = B·L⁻ᵀ and
 * (AAᵀ)z = rhs solved by pivoted Cholesky, so that redundant constraints are tolerated. work: n·m + m·m + 2m. */
static void kkt_min_norm(const double *q, const double *b, int32_t m, int32_t n, const double *rhs, double *c,
                         double *work)
{
    double *at = work;          /* n×m: column j = L⁻¹·B[j,:]ᵀ */
    double *g = at + n * m;     /* m×m */
    double *z = g + m * m;      /* m */
    int *perm = (int *)(z + m); /* m */
    for (int32_t j = 0; j < m; ++j) {
        double col[FC_DUAL_MAX_COEFS];
        for (int32_t i = 0; i < n; ++i) {
            col[i] = b[j * n + i];
        }
        linalg_forward(q, n, col);
        for (int32_t i = 0; i < n; ++i) {
            at[i * m + j] = col[i];
        }
    }
    for (int32_t j = 0; j < m; ++j) {
        for (int32_t k = 0; k < m; ++k) {
            double s = 0.0;
            for (int32_t i = 0; i < n; ++i) {
                s += at[i * m + j] * at[i * m + k];
            }
            g[j * m + k] = s;
        }
    }
    for (int32_t j = 0; j < m; ++j) {
        z[j] = rhs[j];
    }
    int rank = 0;
    linalg_psd_solve(g, m, z, 1e-14, perm, &rank);
    for (int32_t i = 0; i < n; ++i) {
        double s = 0.0;
        for (int32_t j = 0; j < m; ++j) {
            s += at[i * m + j] * z[j];
        }
        c[i] = s;
    }
    linalg_backward_t(q, n, c);
}

static double constraint_residual(const double *b, int32_t m, int32_t n, int32_t j0, const double *c, double *res)
{
    double worst = 0.0;
    for (int32_t j = 0; j < m; ++j) {
        double s = j == j0 ? -1.0 : 0.0;
        for (int32_t i = 0; i < n; ++i) {
            s += b[j * n + i] * c[i];
        }
        res[j] = s;
        worst = fmax(worst, fabs(s));
    }
    return worst;
}

static fc_result dual_compact(const fc_filter1d *phi, const fc_dual_spec *s, fc_filter1d *dual, fc_dual_info *info)
{
    const int32_t r = s->gen_degree, q = s->refine;
    const double half = s->half_width;
    if (r < 0 || r > FC_FILTER_MAX_DEGREE || q < 1 || !(half > 0.0) || !isfinite(half)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (s->objective != FC_DUAL_MIN_L2 && s->objective != FC_DUAL_SMOOTH) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double nint_d = 2.0 * half * (double)q;
    if (nint_d > (double)FC_FILTER_MAX_PIECES) {
        return FC_ERR_CAPACITY;
    }
    const int32_t nint = (int32_t)lround(nint_d);
    if (fabs(nint_d - (double)nint) > 1e-9) {
        return FC_ERR_INVALID_ARGUMENT; /* support ends must be knots */
    }
    const int32_t n = nint - r;
    if (n < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (n > FC_DUAL_MAX_COEFS) {
        return FC_ERR_CAPACITY;
    }
    fc_filter1d shape;
    fc_result rc = fc_bspline_filter(r, &shape);
    if (rc != FC_OK) {
        return rc;
    }
    shape.step = 1.0 / (double)q;
    fc_filter1d probe = shape; /* the whole support, to find the overlapping shifts */
    probe.x0 = -half;
    probe.npieces = nint;
    int32_t jlo, jhi;
    overlap_shifts(&probe, phi, &jlo, &jhi);
    const int32_t m = jhi - jlo + 1, j0 = -jlo;
    fc_filter1d *gens = malloc(sizeof *gens * (size_t)n);
    double *mem = malloc(sizeof(double) * (size_t)(n * n + m * n + 2 * n + m + n * m + m * m + 2 * m));
    if (!gens || !mem) {
        free(gens);
        free(mem);
        return FC_ERR_NO_MEMORY;
    }
    double *qm = mem, *b = qm + n * n, *c = b + m * n, *dc = c + n, *res = dc + n, *work = res + m;
    for (int32_t i = 0; i < n; ++i) {
        gens[i] = shape;
        gens[i].x0 = -half + (double)i / (double)q;
    }
    for (int32_t j = 0; j < m; ++j) {
        for (int32_t i = 0; i < n; ++i) {
            b[j * n + i] = filter_product_integral(&gens[i], phi, (double)(jlo + j));
        }
    }
    objective_matrix(gens, n, s->objective, qm);
    rc = linalg_cholesky(qm, n) == 0 ? FC_OK : FC_ERR_NUMERICAL;
    double worst = 0.0;
    if (rc == FC_OK) {
        for (int32_t j = 0; j < m; ++j) {
            res[j] = j == j0 ? 1.0 : 0.0;
        }
        kkt_min_norm(qm, b, m, n, res, c, work);
        worst = constraint_residual(b, m, n, j0, c, res);
        if (worst < 1e-3) { /* one step of iterative refinement: c += argmin{‖·‖_Q : B·dc = −res} */
            for (int32_t j = 0; j < m; ++j) {
                res[j] = -res[j];
            }
            kkt_min_norm(qm, b, m, n, res, dc, work);
            for (int32_t i = 0; i < n; ++i) {
                c[i] += dc[i];
            }
            worst = constraint_residual(b, m, n, j0, c, res);
        }
    }
    if (rc == FC_OK && worst > DUAL_FEASIBLE_TOL) {
        rc = FC_ERR_NO_SOLUTION;
    }
    if (info) {
        memset(info, 0, sizeof *info);
        info->biorth_bound = worst;
        info->ncoef = n;
        info->coef_origin = -half + 0.5 * (double)(r + 1) / (double)q;
        for (int32_t i = 0; i < n; ++i) {
            info->coef[i] = c[i];
        }
    }
    if (rc == FC_OK) {
        filter_clear(dual);
        dual->x0 = -half;
        dual->step = shape.step;
        dual->npieces = nint;
        dual->degree = r;
        for (int32_t i = 0; i < n; ++i) {
            for (int32_t p = 0; p <= r; ++p) {
                for (int32_t e = 0; e <= r; ++e) {
                    dual->coef[i + p][e] += c[i] * shape.coef[p][e];
                }
            }
        }
        if (info) {
            fill_norms(dual, info);
        }
    }
    free(gens);
    free(mem);
    return rc;
}

fc_result fc_dual_design(fc_basis_kind kind, const fc_dual_spec *spec, fc_filter1d *dual, fc_dual_info *info)
{
    if (!spec || !dual) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_filter1d phi;
    fc_result r = fc_basis_filter(kind, &phi);
    if (r != FC_OK) {
        return r;
    }
    if (spec->kind == FC_DUAL_EXACT) {
        return dual_exact(&phi, spec->tolerance, dual, info);
    }
    if (spec->kind == FC_DUAL_COMPACT) {
        return dual_compact(&phi, spec, dual, info);
    }
    return FC_ERR_INVALID_ARGUMENT;
}
