/* Validation of a light-field view, its direction weights and its flux through S.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "filtercam/basis.h"
#include "filtercam/photometry.h"
#include "photometry/lf_axis.h"
#include "photometry/lf_internal.h"

#define GL_NODES 8 /* per linear piece of φ; cos⁴θ varies little over one sample */

static fc_result fail(char *err, size_t errlen, const char *msg)
{
    if (err && errlen) {
        snprintf(err, errlen, "%s", msg);
    }
    return FC_ERR_INVALID_ARGUMENT;
}

fc_result fc_lf_validate(const fc_lf_view *lf, char *err, size_t errlen)
{
    if (!lf || !lf->values) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (lf->nx < 1 || lf->ny < 1 || lf->na < 1 || lf->nb < 1) {
        return fail(err, errlen, "every light-field axis needs at least one sample");
    }
    const double steps[4] = {lf->dx, lf->dy, lf->da, lf->db};
    const double origins[4] = {lf->x0, lf->y0, lf->a0, lf->b0};
    for (int k = 0; k < 4; ++k) {
        if (!(isfinite(steps[k]) && steps[k] > 0.0)) {
            return fail(err, errlen, "light-field sample steps must be finite and positive");
        }
        if (!isfinite(origins[k])) {
            return fail(err, errlen, "light-field origins must be finite");
        }
    }
    const int64_t n = lf_count(lf);
    for (int64_t s = 0; s < n; ++s) {
        if (!isfinite(lf->values[s])) {
            return fail(err, errlen, "the light field has non-finite (NaN) samples");
        }
        if (lf->variance && !(isfinite(lf->variance[s]) && lf->variance[s] >= 0.0f)) {
            return fail(err, errlen, "the light field's variance has negative or non-finite samples");
        }
    }
    return FC_OK;
}

/* Gauss–Legendre nodes (slopes) and weights (× φ_k) of one direction sample's basis function. */
static int axis_rule(int32_t k, int32_t n, double origin, double step, const double *gx, const double *gw,
                     double *nodes, double *weights)
{
    int m = 0;
    const double lo[2] = {-lf_axis_extent_left(k), 0.0};
    const double hi[2] = {0.0, lf_axis_extent_right(k, n)};
    for (int p = 0; p < 2; ++p) {
        const double half = 0.5 * (hi[p] - lo[p]), mid = 0.5 * (hi[p] + lo[p]);
        for (int g = 0; g < GL_NODES; ++g) {
            const double u = mid + half * gx[g];
            nodes[m] = origin + ((double)k + u) * step;
            weights[m] = gw[g] * half * step * lf_axis_phi(k, n, u);
            ++m;
        }
    }
    return m;
}

fc_result lf_direction_weights(const fc_lf_view *lf, double *w)
{
    double gx[GL_NODES], gw[GL_NODES];
    fc_result rc = fc_gauss_legendre(GL_NODES, gx, gw);
    if (rc != FC_OK) {
        return rc;
    }
    double an[2 * GL_NODES], aw[2 * GL_NODES], bn[2 * GL_NODES], bw[2 * GL_NODES];
    for (int32_t j = 0; j < lf->nb; ++j) {
        const int mb = axis_rule(j, lf->nb, lf->b0, lf->db, gx, gw, bn, bw);
        for (int32_t i = 0; i < lf->na; ++i) {
            const int ma = axis_rule(i, lf->na, lf->a0, lf->da, gx, gw, an, aw);
            double sum = 0.0;
            for (int q = 0; q < mb; ++q) {
                for (int p = 0; p < ma; ++p) {
                    sum += aw[p] * bw[q] * lf_cos4(an[p], bn[q]);
                }
            }
            w[(int64_t)j * lf->na + i] = sum;
        }
    }
    return FC_OK;
}

fc_result fc_lf_flux(const fc_lf_view *lf, double *flux, double *flux_var, double *weights)
{
    fc_result rc = fc_lf_validate(lf, NULL, 0);
    if (rc != FC_OK) {
        return rc;
    }
    if (!flux) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (flux_var && !lf->variance) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int64_t ndir = (int64_t)lf->na * lf->nb;
    double *w = weights ? weights : malloc((size_t)ndir * sizeof *w);
    if (!w) {
        return FC_ERR_NO_MEMORY;
    }
    rc = lf_direction_weights(lf, w);
    if (rc == FC_OK) {
        const double area = LF_MM2_TO_M2 * lf->dx * lf->dy;
        double sum = 0.0, var = 0.0;
        const int64_t npos = (int64_t)lf->nx * lf->ny;
        for (int64_t p = 0; p < npos; ++p) {
            for (int64_t d = 0; d < ndir; ++d) {
                sum += (double)lf->values[p * ndir + d] * w[d];
                if (flux_var) {
                    var += (double)lf->variance[p * ndir + d] * w[d] * w[d];
                }
            }
        }
        *flux = area * sum;
        if (flux_var) {
            *flux_var = area * area * var;
        }
    }
    if (!weights) {
        free(w);
    }
    return rc;
}
