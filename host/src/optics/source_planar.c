/* Planar emitters: frames from poses, ray–plane hits, and the projective forms of a ray family onto the emitter.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/source_internal.h"

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

fc_result frame_from_pose(const fc_pose *pose, fc_frame *f)
{
    double len = 0.0;
    for (int k = 0; k < 3; ++k) {
        if (!isfinite(pose->centre[k]) || !isfinite(pose->normal[k])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        len += pose->normal[k] * pose->normal[k];
    }
    len = sqrt(len);
    if (!(len > 0.0) || !isfinite(pose->rotation)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (int k = 0; k < 3; ++k) {
        f->c[k] = pose->centre[k];
        f->n[k] = pose->normal[k] / len;
    }
    /* reference axis: x̂ projected onto the plane (ŷ when the normal is nearly along x) */
    double ref[3] = {1.0, 0.0, 0.0};
    if (fabs(f->n[0]) > 0.9) {
        ref[0] = 0.0, ref[1] = 1.0;
    }
    const double rn = dot3(ref, f->n);
    double e[3] = {ref[0] - rn * f->n[0], ref[1] - rn * f->n[1], ref[2] - rn * f->n[2]};
    const double el = sqrt(dot3(e, e));
    for (int k = 0; k < 3; ++k) {
        e[k] /= el;
    }
    double g[3];
    cross3(e, f->n, g); /* e × n: for n = −ẑ and e = x̂ this is +ŷ */
    const double cr = cos(pose->rotation), sr = sin(pose->rotation);
    for (int k = 0; k < 3; ++k) {
        f->e1[k] = cr * e[k] + sr * g[k];
        f->e2[k] = -sr * e[k] + cr * g[k];
    }
    /* snap round-off so that axis-aligned emitters are recognised exactly as such */
    for (int k = 0; k < 3; ++k) {
        if (fabs(f->e1[k]) < 1e-15) {
            f->e1[k] = 0.0;
        }
        if (fabs(f->e2[k]) < 1e-15) {
            f->e2[k] = 0.0;
        }
    }
    return FC_OK;
}

int frame_hit(const fc_frame *f, double x, double y, double a, double b, double *alpha, double *beta, double *cos_emit)
{
    /* the ray comes down along −D, D = (−a, −b, 1); it must leave the front: n·(−D) > 0 */
    const double nd = -f->n[0] * a - f->n[1] * b + f->n[2];
    if (!(nd < 0.0)) {
        return 0;
    }
    const double tau = (f->n[0] * (f->c[0] - x) + f->n[1] * (f->c[1] - y) + f->n[2] * f->c[2]) / nd;
    if (!(tau > 0.0)) {
        return 0;
    }
    const double p[3] = {x - a * tau - f->c[0], y - b * tau - f->c[1], tau - f->c[2]};
    *alpha = dot3(f->e1, p);
    *beta = dot3(f->e2, p);
    if (cos_emit) {
        *cos_emit = -nd / sqrt(a * a + b * b + 1.0);
    }
    return 1;
}

void fam_init(fc_fam *fam, const double c[3], double zt)
{
    for (int k = 0; k < 3; ++k) {
        fam->c[k] = c[k];
    }
    fam->zt = zt;
    const double inv = 1.0 / (zt - c[2]);
    fam->ak = -inv;
    fam->a0 = c[0] * inv;
    fam->b0 = c[1] * inv;
    fam->xk = -c[2] * inv;
    fam->x0 = c[0] + c[0] * c[2] * inv;
    fam->y0 = c[1] + c[1] * c[2] * inv;
}

/* e·(T − C) as an affine form in (u, v). */
static fc_aff dir_form(const double e[3], const fc_fam *fam)
{
    fc_aff r = {e[0], e[1], -e[0] * fam->c[0] - e[1] * fam->c[1] + e[2] * (fam->zt - fam->c[2])};
    return r;
}

void planar_forms(fc_slicer *sl, const fc_frame *f)
{
    const fc_fam *fam = &sl->fam;
    const double q[3] = {fam->c[0] - f->c[0], fam->c[1] - f->c[1], fam->c[2] - f->c[2]};
    const double k = -dot3(f->n, q);   /* n·(c − C): P = C + (k/den)(T − C) */
    sl->visible = dot3(f->n, q) > 0.0; /* C in front of the emitter plane */
    sl->den = dir_form(f->n, fam);
    const fc_aff w1 = dir_form(f->e1, fam), w2 = dir_form(f->e2, fam);
    const double q1 = dot3(f->e1, q), q2 = dot3(f->e2, q);
    const fc_aff na = {q1 * sl->den.u + k * w1.u, q1 * sl->den.v + k * w1.v, q1 * sl->den.c + k * w1.c};
    const fc_aff nb = {q2 * sl->den.u + k * w2.u, q2 * sl->den.v + k * w2.v, q2 * sl->den.c + k * w2.c};
    sl->na = na;
    sl->nb = nb;
    sl->sigma = fam->zt > fam->c[2] ? -1.0 : 1.0;
}

void planar_corners(const fc_slicer *sl, const fc_frame *f, double hw, double hh, double u[4], double v[4])
{
    const fc_fam *fam = &sl->fam;
    for (int i = 0; i < 4; ++i) {
        const double sa = (i & 1) ? hw : -hw, sb = (i & 2) ? hh : -hh;
        double p[3];
        for (int k = 0; k < 3; ++k) {
            p[k] = f->c[k] + sa * f->e1[k] + sb * f->e2[k];
        }
        const double t = (fam->zt - fam->c[2]) / (p[2] - fam->c[2]);
        u[i] = fam->c[0] + (p[0] - fam->c[0]) * t;
        v[i] = fam->c[1] + (p[1] - fam->c[1]) * t;
    }
}

double lines_next(const fc_lines *l, double w)
{
    const double q = l->qw * w + l->q0;
    if (q == 0.0) {
        return INFINITY;
    }
    const double g = (l->pw * w + l->p0) / q;
    /* dg/dw has the sign of pw·q0 − p0·qw (constant where q keeps its sign) */
    const double slope = l->pw * l->q0 - l->p0 * l->qw;
    if (slope == 0.0) {
        return INFINITY;
    }
    const double kf = (g - l->g0) / l->dg;
    for (int attempt = 0; attempt < 3; ++attempt) {
        double k = slope > 0.0 ? floor(kf) + 1.0 + attempt : ceil(kf) - 1.0 - attempt;
        if (slope > 0.0 && k < 0.0) {
            k = 0.0;
        }
        if (slope < 0.0 && k > l->kmax) {
            k = l->kmax;
        }
        if (k < 0.0 || k > l->kmax) {
            return INFINITY;
        }
        const double gk = l->g0 + k * l->dg;
        const double den = l->pw - gk * l->qw;
        if (den == 0.0) {
            return INFINITY;
        }
        const double wk = (gk * l->q0 - l->p0) / den;
        if (wk > w) {
            return wk;
        }
    }
    return INFINITY;
}
