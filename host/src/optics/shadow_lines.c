/* Shadow lines: the sensor columns and rows where an image behind a tensor-product filter is not smooth because a
 * filter knot's line, seen from the sensor point, touches an emitter's outline (docs/forward-model.md §8).
 * SPDX-License-Identifier: MIT
 *
 * The plane through the sensor point Q and the knot line x = x_k of S contains the y direction, so whether it
 * touches an emitter depends on Q_x alone: the lines are columns (rows for the knots in y). The ray from an
 * emitter point P through the knot line reaches the sensor plane z = −d at Q_x = x_k − (P_x − x_k)·d/P_z, and the
 * columns are the extremes of that over the outline (a disk: a tangent), or its value at a corner (rectangles,
 * panels) or at the point itself (point sources). */
#include <math.h>

#include "optics/forward_internal.h"

/* Add the pixel position (index units) of the sensor coordinate q (world) along one axis, if on the sensor. */
static void add_line(const fc_head_ctx *h, int axis, double q, double *out, size_t cap, size_t *n)
{
    const double pitch = axis ? h->g.pitch_y : h->g.pitch_x, centre = axis ? h->yn : h->xm;
    const int32_t pixels = axis ? h->g.height : h->g.width;
    const double u = (q - centre) / pitch + 0.5 * pixels - 0.5;
    if (u > 0.0 && u < pixels - 1 && *n < cap) {
        out[(*n)++] = u;
    }
}

/* Q along the axis for the emitter point P and the knot x_k. */
static double through_knot(const fc_head_ctx *h, int axis, const double P[3], double xk)
{
    return xk - (P[axis] - xk) * h->g.d / P[2];
}

/* The two tangents of a disk (frame f, radius r): the extremes over φ of
 * g(φ) = (P_axis − x_k)/P_z, P = c + r(cos φ e1 + sin φ e2) = (A + B cos φ + C sin φ)/(D + E cos φ + F sin φ); its
 * derivative vanishes where (AE − BD) sin φ + (CD − AF) cos φ + (CE − BF) = 0. */
static void disk_lines(const fc_head_ctx *h, int axis, const fc_frame *f, double r, double xk, double *out, size_t cap,
                       size_t *n)
{
    const double A = f->c[axis] - xk, B = r * f->e1[axis], C = r * f->e2[axis];
    const double D = f->c[2], E = r * f->e1[2], F = r * f->e2[2];
    const double a = A * E - B * D, b = C * D - A * F, c = C * E - B * F, R = hypot(a, b);
    if (!(R > 0.0)) {
        return;
    }
    const double pi = 3.14159265358979323846, psi = atan2(b, a), s = asin(fmax(-1.0, fmin(1.0, -c / R)));
    const double phi[2] = {s - psi, pi - s - psi};
    for (int k = 0; k < 2; ++k) {
        const double P[3] = {f->c[0] + r * (cos(phi[k]) * f->e1[0] + sin(phi[k]) * f->e2[0]),
                             f->c[1] + r * (cos(phi[k]) * f->e1[1] + sin(phi[k]) * f->e2[1]),
                             f->c[2] + r * (cos(phi[k]) * f->e1[2] + sin(phi[k]) * f->e2[2])};
        add_line(h, axis, through_knot(h, axis, P, xk), out, cap, n);
    }
}

static void corner_lines(const fc_head_ctx *h, int axis, const fc_frame *f, double hw, double hh, double xk,
                         double *out, size_t cap, size_t *n)
{
    for (int i = 0; i < 4; ++i) {
        const double sa = (i & 1) ? hw : -hw, sb = (i & 2) ? hh : -hh;
        const double P[3] = {f->c[0] + sa * f->e1[0] + sb * f->e2[0], f->c[1] + sa * f->e1[1] + sb * f->e2[1],
                             f->c[2] + sa * f->e1[2] + sb * f->e2[2]};
        add_line(h, axis, through_knot(h, axis, P, xk), out, cap, n);
    }
}

size_t shadow_lines(const fc_head_ctx *h, int axis, double *out, size_t cap)
{
    size_t n = 0;
    if (h->pinhole) {
        return 0;
    }
    const fc_axis_w *kw = axis ? &h->ky : &h->kx;
    for (int32_t p = 0; p <= kw->f->npieces; ++p) {
        const double xk = kw->lo + p * kw->h * kw->f->step;
        for (size_t k = 0; k < h->nleaves; ++k) {
            const fc_source *s = h->leaves[k].src;
            switch (s->kind) {
            case FC_SOURCE_DISK:
                disk_lines(h, axis, &s->u.disk.f, s->u.disk.radius, xk, out, cap, &n);
                break;
            case FC_SOURCE_LED:
                disk_lines(h, axis, &s->u.led.f, s->u.led.radius, xk, out, cap, &n);
                break;
            case FC_SOURCE_RECT:
                corner_lines(h, axis, &s->u.rect.f, s->u.rect.half_w, s->u.rect.half_h, xk, out, cap, &n);
                break;
            case FC_SOURCE_PANEL:
                corner_lines(h, axis, &s->u.panel.f, s->u.panel.half_w, s->u.panel.half_h, xk, out, cap, &n);
                break;
            case FC_SOURCE_POINT:
                add_line(h, axis, through_knot(h, axis, s->u.point.p, xk), out, cap, &n);
                break;
            default: /* light fields: their grid lines are left to the interpolation's checks */
                break;
            }
        }
    }
    return n;
}
