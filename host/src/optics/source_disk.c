/* Disk emitters (Lambertian disk, cosⁿ LED): radiance per ray, the conic slice of a ray family, LED flux through S.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "filtercam/basis.h"
#include "optics/source_internal.h"

static const double pi = 3.14159265358979323846;

static const fc_frame *disk_frame(const fc_source *s, double *radius)
{
    if (s->kind == FC_SOURCE_LED) {
        *radius = s->u.led.radius;
        return &s->u.led.f;
    }
    *radius = s->u.disk.radius;
    return &s->u.disk.f;
}

/* b^k (k ≥ 0) by squaring: pow dominated the integrals. */
static double power_by_squaring(double b, int32_t k)
{
    double v = 1.0;
    for (; k > 0; k >>= 1, b *= b) {
        if (k & 1) {
            v *= b;
        }
    }
    return v;
}

double led_radiance(const fc_source *s, double ce)
{
    const double e = s->u.led.exponent - 1.0;
    if (!(e == floor(e) && e <= 32.0)) {
        return s->u.led.l0 * pow(ce, e);
    }
    return s->u.led.l0 * power_by_squaring(ce, (int32_t)e); /* integer exponents, the common case */
}

double led_radiance_sq(const fc_source *s, double ce2)
{
    const double half = 0.5 * (s->u.led.exponent - 1.0);
    if (half == floor(half) && half <= 16.0) { /* n − 1 even: cos^(n−1) = (cos²)^((n−1)/2), no square root */
        return s->u.led.l0 * power_by_squaring(ce2, (int32_t)half);
    }
    return led_radiance(s, sqrt(ce2));
}

static double disk_radiance_ray(const fc_source *s, double x, double y, double a, double b)
{
    double r, al, be, ce;
    const fc_frame *f = disk_frame(s, &r);
    if (!frame_hit(f, x, y, a, b, &al, &be, &ce) || al * al + be * be > r * r) {
        return 0.0;
    }
    if (s->kind == FC_SOURCE_DISK) {
        return s->u.disk.radiance;
    }
    return led_radiance(s, ce);
}

/* Add c·f·g to the conic coefficients (quu, quv, qvv, qu, qv, q0) with q = Σ c·f·g. */
static void conic_add(double q[6], fc_aff f, fc_aff g, double c)
{
    q[0] += c * f.u * g.u;
    q[1] += c * 0.5 * (f.u * g.v + f.v * g.u);
    q[2] += c * f.v * g.v;
    q[3] += c * 0.5 * (f.u * g.c + f.c * g.u);
    q[4] += c * 0.5 * (f.v * g.c + f.c * g.v);
    q[5] += c * f.c * g.c;
}

/* The roots lo ≤ hi of A w² + 2B w + C = 0 (A < 0, positive discriminant), computed stably. */
static void quadratic_range(double A, double B, double C, double *lo, double *hi)
{
    const double disc = B * B - A * C;
    const double t = -(B + copysign(sqrt(fmax(disc, 0.0)), B));
    const double w1 = t / A, w2 = t != 0.0 ? C / t : -B / A;
    *lo = fmin(w1, w2);
    *hi = fmax(w1, w2);
}

static void disk_slicer_init(fc_slicer *sl)
{
    double r;
    const fc_frame *f = disk_frame(sl->src, &r);
    planar_forms(sl, f);
    for (int k = 0; k < 6; ++k) {
        sl->q[k] = 0.0;
    }
    conic_add(sl->q, sl->na, sl->na, 1.0);
    conic_add(sl->q, sl->nb, sl->nb, 1.0);
    conic_add(sl->q, sl->den, sl->den, -r * r);
    sl->constant = sl->src->kind == FC_SOURCE_DISK;
    sl->value = sl->constant ? sl->src->u.disk.radiance : 0.0;
    /* u-range: the discriminant of the v-quadratic, (quv² − qvv·quu)u² + 2(quv·qv − qvv·qu)u + qv² − qvv·q0 */
    const double *q = sl->q;
    const double A = q[1] * q[1] - q[2] * q[0], B = q[1] * q[4] - q[2] * q[3], C = q[4] * q[4] - q[2] * q[5];
    const double disc = B * B - A * C;
    if (!sl->visible || !(q[2] > 0.0) || !(A < 0.0) || !(disc > 0.0)) {
        sl->visible = 0; /* not an ellipse: the family does not see the disk */
        return;
    }
    quadratic_range(A, B, C, &sl->ulo, &sl->uhi);
    /* v-range: the same with the roles of u and v exchanged */
    quadratic_range(q[1] * q[1] - q[0] * q[2], q[1] * q[3] - q[0] * q[4], q[3] * q[3] - q[0] * q[5], &sl->vlo,
                    &sl->vhi);
    sl->sqrt_ends = 1;
}

static size_t disk_ubreaks(const fc_slicer *sl, double u0, double u1, const double *vk, size_t nvk, double *u,
                           size_t cap)
{
    size_t n = 0;
    const double *q = sl->q;
    for (size_t j = 0; j < nvk && n + 2 <= cap; ++j) {
        /* conic at v = vk: quu u² + 2(quv vk + qu) u + (qvv vk² + 2 qv vk + q0) = 0 */
        const double v = vk[j];
        const double A = q[0], B = q[1] * v + q[3], C = q[2] * v * v + 2.0 * q[4] * v + q[5];
        const double disc = B * B - A * C;
        if (!(disc > 0.0) || A == 0.0) {
            continue;
        }
        const double t = -(B + copysign(sqrt(disc), B));
        const double r[2] = {t / A, t != 0.0 ? C / t : -B / A};
        for (int i = 0; i < 2; ++i) {
            if (r[i] > u0 && r[i] < u1) {
                u[n++] = r[i];
            }
        }
    }
    return n;
}

static void disk_slice(const fc_slicer *sl, double u, fc_slice *out)
{
    const double *q = sl->q;
    const double B = q[1] * u + q[4], C = q[0] * u * u + 2.0 * q[3] * u + q[5];
    const double disc = B * B - q[2] * C;
    out->nvlines = 0;
    if (!(disc > 0.0)) {
        out->vlo = out->vhi = 0.0;
        return;
    }
    const double sq = sqrt(disc);
    const double t = -(B + copysign(sq, B));
    const double r1 = t / q[2], r2 = t != 0.0 ? C / t : -B / q[2];
    out->vlo = fmin(r1, r2);
    out->vhi = fmax(r1, r2);
}

double led_through_fraction(const fc_source *s)
{
    /* fraction of ∫cosⁿθ′dω (front hemisphere) in directions d with d_z < 0. With d = cosθ′·n + sinθ′·(cosφ·e1 +
     * sinφ·e2), d_z = A + B·cos(φ − φ0), A = n_z cosθ′, B = sinθ′·|(e1_z, e2_z)|: the φ-measure is 2·acos(A/B)
     * when |A| < B, else 2π or 0. Integrated over θ′ by Gauss–Legendre, split where |A| = B (a kink). */
    const fc_frame *f = &s->u.led.f;
    const double nz = f->n[2], ez = sqrt(f->e1[2] * f->e1[2] + f->e2[2] * f->e2[2]);
    const double ex = s->u.led.exponent;
    double xg[32], wg[32];
    (void)fc_gauss_legendre(32, xg, wg);
    const double split = atan2(fabs(nz), ez); /* θ′ where |n_z|cosθ′ = ez·sinθ′ */
    const double lim[3] = {0.0, split, 0.5 * pi};
    double sum = 0.0;
    for (int p = 0; p < 2; ++p) {
        const double c = 0.5 * (lim[p] + lim[p + 1]), h = 0.5 * (lim[p + 1] - lim[p]);
        for (int i = 0; i < 32; ++i) {
            const double th = c + h * xg[i];
            const double A = nz * cos(th), B = ez * sin(th);
            double m;
            if (B <= fabs(A)) {
                m = A < 0.0 ? 2.0 * pi : 0.0;
            } else {
                m = 2.0 * acos(fmax(-1.0, fmin(1.0, A / B)));
            }
            sum += h * wg[i] * pow(cos(th), ex) * sin(th) * m;
        }
    }
    return sum * (ex + 1.0) / (2.0 * pi); /* ∫cosⁿθ′ dω over the hemisphere = 2π/(n + 1) */
}

const fc_source_ops fc_source_disk_ops = {
    .radiance_ray = disk_radiance_ray,
    .slicer_init = disk_slicer_init,
    .ubreaks = disk_ubreaks,
    .slice = disk_slice,
};
