/* Small dense linear algebra for the dual-filter design: Cholesky, pivoted Cholesky, polynomial roots.
 * SPDX-License-Identifier: MIT */
#include "optics/linalg.h"

#include <math.h>

int linalg_cholesky(double *a, int n)
{
    for (int j = 0; j < n; ++j) {
        double d = a[j * n + j];
        for (int k = 0; k < j; ++k) {
            d -= a[j * n + k] * a[j * n + k];
        }
        if (!(d > 0.0)) {
            return -1;
        }
        d = sqrt(d);
        a[j * n + j] = d;
        for (int i = j + 1; i < n; ++i) {
            double s = a[i * n + j];
            for (int k = 0; k < j; ++k) {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
        for (int i = 0; i < j; ++i) {
            a[i * n + j] = 0.0;
        }
    }
    return 0;
}

void linalg_forward(const double *l, int n, double *b)
{
    for (int i = 0; i < n; ++i) {
        double s = b[i];
        for (int k = 0; k < i; ++k) {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

void linalg_backward_t(const double *l, int n, double *b)
{
    for (int i = n - 1; i >= 0; --i) {
        double s = b[i];
        for (int k = i + 1; k < n; ++k) {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

static void swap_d(double *x, double *y)
{
    double t = *x;
    *x = *y;
    *y = t;
}

void linalg_psd_solve(double *a, int n, double *b, double rel_tol, int *perm, int *rank)
{
    double dmax = 0.0;
    for (int i = 0; i < n; ++i) {
        perm[i] = i;
        dmax = fmax(dmax, a[i * n + i]);
    }
    int r = 0;
    for (int k = 0; k < n; ++k) {
        int piv = k;
        for (int j = k + 1; j < n; ++j) {
            if (a[j * n + j] > a[piv * n + piv]) {
                piv = j;
            }
        }
        if (!(a[piv * n + piv] > rel_tol * dmax)) {
            break;
        }
        if (piv != k) { /* symmetric swap of row/column k and piv (full storage) */
            for (int j = 0; j < n; ++j) {
                swap_d(&a[k * n + j], &a[piv * n + j]);
            }
            for (int i = 0; i < n; ++i) {
                swap_d(&a[i * n + k], &a[i * n + piv]);
            }
            int t = perm[k];
            perm[k] = perm[piv];
            perm[piv] = t;
        }
        const double lkk = sqrt(a[k * n + k]);
        a[k * n + k] = lkk;
        for (int i = k + 1; i < n; ++i) {
            a[i * n + k] /= lkk;
        }
        for (int i = k + 1; i < n; ++i) {
            for (int j = k + 1; j <= i; ++j) {
                a[i * n + j] -= a[i * n + k] * a[j * n + k];
                a[j * n + i] = a[i * n + j];
            }
        }
        r = k + 1;
    }
    /* permuted right-hand side, solve the leading r×r block L·Lᵀ, zero the rest */
    double pb[n > 0 ? n : 1];
    for (int i = 0; i < n; ++i) {
        pb[i] = b[perm[i]];
    }
    for (int i = 0; i < r; ++i) {
        double s = pb[i];
        for (int k = 0; k < i; ++k) {
            s -= a[i * n + k] * pb[k];
        }
        pb[i] = s / a[i * n + i];
    }
    for (int i = r - 1; i >= 0; --i) {
        double s = pb[i];
        for (int k = i + 1; k < r; ++k) {
            s -= a[k * n + i] * pb[k];
        }
        pb[i] = s / a[i * n + i];
    }
    for (int i = r; i < n; ++i) {
        pb[i] = 0.0;
    }
    for (int i = 0; i < n; ++i) {
        b[perm[i]] = pb[i];
    }
    *rank = r;
}

static void poly_eval(const double complex *c, int deg, double complex z, double complex *p, double complex *dp)
{
    double complex v = c[deg], d = 0.0;
    for (int k = deg - 1; k >= 0; --k) {
        d = d * z + v;
        v = v * z + c[k];
    }
    *p = v;
    *dp = d;
}

int linalg_poly_roots(const double *coef, int deg, double complex *roots)
{
    if (deg < 1 || deg > 32 || coef[deg] == 0.0) {
        return -1;
    }
    double complex c[33];
    double bound = 0.0;
    for (int k = 0; k <= deg; ++k) {
        c[k] = coef[k] / coef[deg];
    }
    for (int k = 0; k < deg; ++k) {
        bound = fmax(bound, cabs(c[k]));
    }
    const double rad = 0.5 * (1.0 + bound); /* Cauchy: all roots within 1 + max|c_k| */
    for (int i = 0; i < deg; ++i) {
        roots[i] = rad * cexp(I * (6.283185307179586 * i / deg + 0.4));
    }
    int converged = 0;
    for (int it = 0; it < 1000 && !converged; ++it) {
        converged = 1;
        for (int i = 0; i < deg; ++i) {
            double complex p, dp;
            poly_eval(c, deg, roots[i], &p, &dp);
            if (p == 0.0) {
                continue;
            }
            const double complex ratio = p / dp;
            double complex s = 0.0;
            for (int j = 0; j < deg; ++j) {
                if (j != i) {
                    s += 1.0 / (roots[i] - roots[j]);
                }
            }
            const double complex w = ratio / (1.0 - ratio * s);
            roots[i] -= w;
            if (cabs(w) > 1e-15 * fmax(1.0, cabs(roots[i]))) {
                converged = 0;
            }
        }
    }
    for (int i = 0; i < deg; ++i) { /* Newton polish */
        for (int it = 0; it < 3; ++it) {
            double complex p, dp;
            poly_eval(c, deg, roots[i], &p, &dp);
            if (dp != 0.0) {
                roots[i] -= p / dp;
            }
        }
    }
    return converged ? 0 : -1;
}

int linalg_csolve(double complex *a, int n, double complex *b)
{
    for (int k = 0; k < n; ++k) {
        int piv = k;
        for (int i = k + 1; i < n; ++i) {
            if (cabs(a[i * n + k]) > cabs(a[piv * n + k])) {
                piv = i;
            }
        }
        if (cabs(a[piv * n + k]) < 1e-300) {
            return -1;
        }
        if (piv != k) {
            for (int j = 0; j < n; ++j) {
                double complex t = a[k * n + j];
                a[k * n + j] = a[piv * n + j];
                a[piv * n + j] = t;
            }
            double complex t = b[k];
            b[k] = b[piv];
            b[piv] = t;
        }
        for (int i = k + 1; i < n; ++i) {
            const double complex f = a[i * n + k] / a[k * n + k];
            for (int j = k; j < n; ++j) {
                a[i * n + j] -= f * a[k * n + j];
            }
            b[i] -= f * b[k];
        }
    }
    for (int i = n - 1; i >= 0; --i) {
        double complex s = b[i];
        for (int j = i + 1; j < n; ++j) {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
    return 0;
}
