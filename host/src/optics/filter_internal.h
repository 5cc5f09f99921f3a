/* Internal helpers on fc_filter1d shared by the optics sources (no validation: callers validated).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_FILTER_INTERNAL_H
#define FILTERCAM_OPTICS_FILTER_INTERNAL_H

#include <stdint.h>
#include <string.h>

#include "filtercam/basis.h"

/** Zero every field (and every coefficient) of f. */
static inline void filter_clear(fc_filter1d *f)
{
    memset(f, 0, sizeof *f);
}

/** Knot p of f (p = 0..npieces). */
static inline double filter_knot(const fc_filter1d *f, int32_t p)
{
    return f->x0 + (double)p * f->step;
}

/** Right end of the support of f. */
static inline double filter_end(const fc_filter1d *f)
{
    return filter_knot(f, f->npieces);
}

/** ∫ f(x)·g(x − shift) dx by Gauss–Legendre on every interval between merged knots (exact up to rounding). */
double filter_product_integral(const fc_filter1d *f, const fc_filter1d *g, double shift);

/** Largest integer w such that f and g(x − w) overlap on a set of positive measure (both symmetric: also −w). */
int32_t filter_overlap_reach(const fc_filter1d *f, const fc_filter1d *g);

/** The m-th derivative of f (m ≤ degree) as a piecewise polynomial of degree − m on the same knots. */
void filter_derivative(const fc_filter1d *f, int m, fc_filter1d *out);

#endif
