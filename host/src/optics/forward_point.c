/* Point sources in the forward model: the one exact ray per sensor point, pixel averages split at filter knots.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/forward_internal.h"

double point_irradiance(const fc_head_ctx *h, const fc_source *pt, double s, double t)
{
    const double q[3] = {h->xm + s, h->yn + t, -h->g.d};
    double ray[4], e;
    if (fc_source_point_ray(pt, q, ray, &e) != FC_OK) {
        return 0.0;
    }
    return head_filter_value(h, ray[0], ray[1]) * e;
}

/* Sensor-local coordinate whose ray from the point crosses S at filter coordinate x (axis: 0 = x, 1 = y). */
static double sensor_of(const fc_head_ctx *h, const double *p, int axis, double x)
{
    const double centre = axis ? h->yn : h->xm;
    return (x - p[axis]) * (p[2] + h->g.d) / p[2] + p[axis] - centre;
}

/* Breaks of the pixel range [lo, hi] along one axis: the sensor images of the filter knots. */
static size_t point_breaks(const fc_head_ctx *h, const double *p, int axis, double lo, double hi, double *out,
                           size_t cap)
{
    const fc_axis_w *k = axis ? &h->ky : &h->kx;
    const double f = p[2] / (p[2] + h->g.d), centre = axis ? h->yn : h->xm;
    const double xlo = p[axis] + (centre + lo - p[axis]) * f, xhi = p[axis] + (centre + hi - p[axis]) * f;
    size_t n = 0;
    out[n++] = lo;
    for (double x = axis_next_knot(k, xlo); x < xhi && n + 1 < cap; x = axis_next_knot(k, x)) {
        const double s = sensor_of(h, p, axis, x);
        if (s > out[n - 1] && s < hi) {
            out[n++] = s;
        }
    }
    out[n++] = hi;
    return n;
}

double point_pixel_average(const fc_head_ctx *h, const fc_source *pt, const double r[4])
{
    const double *p = pt->u.point.p;
    const double area = (r[1] - r[0]) * (r[3] - r[2]);
    if (h->pinhole) {
        /* the ray from p through the pinhole (x_m, y_n, 0) lands at sensor-local (x_m − p_x, y_n − p_y)·d/p_z */
        const double sl = (h->xm - p[0]) * h->g.d / p[2], tl = (h->yn - p[1]) * h->g.d / p[2];
        if (!(sl >= r[0] && sl < r[1] && tl >= r[2] && tl < r[3])) {
            return 0.0;
        }
        const double dx = h->xm - p[0], dy = h->yn - p[1], r2 = dx * dx + dy * dy + p[2] * p[2];
        return pt->u.point.intensity * (p[2] / sqrt(r2)) / (r2 * FC_MM2_TO_M2) / area; /* E_S at the pinhole */
    }
    double bs[FC_FILTER_MAX_PIECES + 2], bt[FC_FILTER_MAX_PIECES + 2];
    const size_t ns = point_breaks(h, p, 0, r[0], r[1], bs, FC_FILTER_MAX_PIECES + 2);
    const size_t nt = point_breaks(h, p, 1, r[2], r[3], bt, FC_FILTER_MAX_PIECES + 2);
    const fc_quad *q = &h->quad;
    double sum = 0.0;
    for (size_t a = 0; a + 1 < ns; ++a) {
        for (size_t b = 0; b + 1 < nt; ++b) {
            const double cs = 0.5 * (bs[a] + bs[a + 1]), hs = 0.5 * (bs[a + 1] - bs[a]);
            const double ct = 0.5 * (bt[b] + bt[b + 1]), ht = 0.5 * (bt[b + 1] - bt[b]);
            double part = 0.0;
            for (int32_t i = 0; i < q->n; ++i) {
                for (int32_t j = 0; j < q->n; ++j) {
                    part += q->w[i] * q->w[j] * point_irradiance(h, pt, cs + hs * q->x[i], ct + ht * q->x[j]);
                }
            }
            sum += hs * ht * part;
        }
    }
    return sum / area;
}
