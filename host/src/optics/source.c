/* Light-source constructors, validation, and the per-ray radiance / flux dispatch over the source kinds.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <string.h>

#include "optics/source_internal.h"

static const double pi = 3.14159265358979323846;

static int finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/* Lowest z over an emitter spanned by hw·e1 and hh·e2 (a disk when disk != 0, radius hw). */
static double lowest_z(const fc_frame *f, double hw, double hh, int disk)
{
    if (disk) {
        return f->c[2] - hw * sqrt(f->e1[2] * f->e1[2] + f->e2[2] * f->e2[2]);
    }
    return f->c[2] - hw * fabs(f->e1[2]) - hh * fabs(f->e2[2]);
}

static fc_result planar_common(fc_source *out, const fc_pose *pose, fc_frame *f, double hw, double hh, int disk)
{
    if (!out || !pose) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!(hw > 0.0) || !(hh > 0.0) || !isfinite(hw) || !isfinite(hh)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_result r = frame_from_pose(pose, f);
    if (r != FC_OK) {
        return r;
    }
    if (!(lowest_z(f, hw, hh, disk) > 0.0)) {
        return FC_ERR_INVALID_ARGUMENT; /* must lie in z > 0 */
    }
    return FC_OK;
}

fc_result fc_source_point(fc_source *out, const double pos[3], double intensity)
{
    if (!out || !pos) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!finite3(pos) || !(pos[2] > 0.0) || !(intensity >= 0.0) || !isfinite(intensity)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_POINT;
    memcpy(out->u.point.p, pos, sizeof out->u.point.p);
    out->u.point.intensity = intensity;
    return FC_OK;
}

fc_result fc_source_disk(fc_source *out, const fc_pose *pose, double radius, double exitance)
{
    fc_frame f;
    fc_result r = planar_common(out, pose, &f, radius, radius, 1);
    if (r != FC_OK) {
        return r;
    }
    if (!(exitance >= 0.0) || !isfinite(exitance)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_DISK;
    out->u.disk.f = f;
    out->u.disk.radius = radius;
    out->u.disk.radiance = exitance / pi;
    return FC_OK;
}

fc_result fc_source_rect(fc_source *out, const fc_pose *pose, double width, double height, double exitance)
{
    fc_frame f;
    fc_result r = planar_common(out, pose, &f, 0.5 * width, 0.5 * height, 0);
    if (r != FC_OK) {
        return r;
    }
    if (!(exitance >= 0.0) || !isfinite(exitance)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_RECT;
    out->u.rect.f = f;
    out->u.rect.half_w = 0.5 * width;
    out->u.rect.half_h = 0.5 * height;
    out->u.rect.radiance = exitance / pi;
    return FC_OK;
}

fc_result fc_source_panel(fc_source *out, const fc_pose *pose, double width, double height, const double *texels,
                          int32_t cols, int32_t rows, fc_interp interp, double scale)
{
    fc_frame f;
    if (!texels) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = planar_common(out, pose, &f, 0.5 * width, 0.5 * height, 0);
    if (r != FC_OK) {
        return r;
    }
    if (cols < 1 || rows < 1 || (int64_t)cols * rows > ((int64_t)1 << 31)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (interp != FC_INTERP_NEAREST && interp != FC_INTERP_LINEAR) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!(scale >= 0.0) || !isfinite(scale)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (int64_t i = 0; i < (int64_t)cols * rows; ++i) {
        if (!(texels[i] >= 0.0) || !isfinite(texels[i])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_PANEL;
    out->u.panel.f = f;
    out->u.panel.half_w = 0.5 * width;
    out->u.panel.half_h = 0.5 * height;
    out->u.panel.scale = scale;
    out->u.panel.texels = texels;
    out->u.panel.cols = cols;
    out->u.panel.rows = rows;
    out->u.panel.interp = interp;
    return FC_OK;
}

fc_result fc_source_led(fc_source *out, const fc_pose *pose, double radius, double exponent, double axial_intensity)
{
    fc_frame f;
    fc_result r = planar_common(out, pose, &f, radius, radius, 1);
    if (r != FC_OK) {
        return r;
    }
    if (!(exponent >= 1.0) || !(exponent <= 1e4)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!(axial_intensity >= 0.0) || !isfinite(axial_intensity)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_LED;
    out->u.led.f = f;
    out->u.led.radius = radius;
    out->u.led.exponent = exponent;
    /* I(0) = ∫ L0 dA over the disk (mm²); I in W/sr and L in W/(m²·sr): convert the area to m² */
    out->u.led.l0 = axial_intensity / (pi * radius * radius * FC_MM2_TO_M2);
    return FC_OK;
}

fc_result fc_led_axial_intensity(double flux_w, double exponent, double *i0)
{
    if (!i0) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!(flux_w >= 0.0) || !isfinite(flux_w) || !(exponent >= 1.0) || !(exponent <= 1e4)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *i0 = flux_w * (exponent + 1.0) / (2.0 * pi);
    return FC_OK;
}

fc_result fc_source_lightfield(fc_source *out, const double *data, const int32_t n[4], const double origin[4],
                               const double step[4], fc_interp interp)
{
    if (!out || !data || !n || !origin || !step) {
        return FC_ERR_NULL_ARGUMENT;
    }
    int64_t total = 1;
    for (int k = 0; k < 4; ++k) {
        if (n[k] < 1 || !isfinite(origin[k]) || !(step[k] > 0.0) || !isfinite(step[k])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        total *= n[k];
        if (total > ((int64_t)1 << 31)) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    if (interp != FC_INTERP_NEAREST && interp != FC_INTERP_LINEAR) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (int64_t i = 0; i < total; ++i) {
        if (!(data[i] >= 0.0) || !isfinite(data[i])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_LIGHTFIELD;
    out->u.lf.data = data;
    memcpy(out->u.lf.n, n, sizeof out->u.lf.n);
    memcpy(out->u.lf.origin, origin, sizeof out->u.lf.origin);
    memcpy(out->u.lf.step, step, sizeof out->u.lf.step);
    out->u.lf.interp = interp;
    return FC_OK;
}

static fc_result validate_depth(const fc_source *s, int depth);

fc_result fc_source_sum(fc_source *out, const fc_source *const *parts, const double *weights, size_t count)
{
    if (!out || !parts) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (count < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t i = 0; i < count; ++i) {
        if (!parts[i]) {
            return FC_ERR_NULL_ARGUMENT;
        }
        if (weights && !isfinite(weights[i])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        fc_result r = validate_depth(parts[i], 2);
        if (r != FC_OK) {
            return r;
        }
    }
    memset(out, 0, sizeof *out);
    out->kind = FC_SOURCE_SUM;
    out->u.sum.parts = parts;
    out->u.sum.weights = weights;
    out->u.sum.count = count;
    return FC_OK;
}

static fc_result validate_depth(const fc_source *s, int depth)
{
    if (!s) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (depth > FC_SOURCE_MAX_DEPTH) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    switch (s->kind) {
    case FC_SOURCE_POINT:
        return (finite3(s->u.point.p) && s->u.point.p[2] > 0.0 && s->u.point.intensity >= 0.0)
                   ? FC_OK
                   : FC_ERR_INVALID_ARGUMENT;
    case FC_SOURCE_DISK:
        return s->u.disk.radius > 0.0 && s->u.disk.radiance >= 0.0 ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FC_SOURCE_RECT:
        return s->u.rect.half_w > 0.0 && s->u.rect.half_h > 0.0 ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FC_SOURCE_PANEL:
        return s->u.panel.texels && s->u.panel.cols >= 1 && s->u.panel.rows >= 1 ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FC_SOURCE_LED:
        return s->u.led.radius > 0.0 && s->u.led.exponent >= 1.0 ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FC_SOURCE_LIGHTFIELD:
        return s->u.lf.data ? FC_OK : FC_ERR_INVALID_ARGUMENT;
    case FC_SOURCE_SUM:
        if (!s->u.sum.parts || s->u.sum.count < 1) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        for (size_t i = 0; i < s->u.sum.count; ++i) {
            if (s->u.sum.weights && !isfinite(s->u.sum.weights[i])) {
                return FC_ERR_INVALID_ARGUMENT;
            }
            fc_result r = validate_depth(s->u.sum.parts[i], depth + 1);
            if (r != FC_OK) {
                return r;
            }
        }
        return FC_OK;
    }
    return FC_ERR_INVALID_ARGUMENT;
}

fc_result fc_source_validate(const fc_source *src)
{
    return validate_depth(src, 1);
}

static double radiance_of(const fc_source *s, double x, double y, double a, double b)
{
    const fc_source_ops *ops = source_ops(s);
    if (ops) {
        return ops->radiance_ray(s, x, y, a, b);
    }
    if (s->kind != FC_SOURCE_SUM) {
        return 0.0; /* a point emits along single rays only */
    }
    double sum = 0.0;
    for (size_t i = 0; i < s->u.sum.count; ++i) {
        sum += (s->u.sum.weights ? s->u.sum.weights[i] : 1.0) * radiance_of(s->u.sum.parts[i], x, y, a, b);
    }
    return sum;
}

fc_result fc_source_radiance(const fc_source *src, double x, double y, double a, double b, double *radiance)
{
    if (!radiance) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_source_validate(src);
    if (r != FC_OK) {
        return r;
    }
    if (!isfinite(x) || !isfinite(y) || !isfinite(a) || !isfinite(b)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *radiance = radiance_of(src, x, y, a, b);
    return FC_OK;
}

fc_result fc_source_point_ray(const fc_source *src, const double q[3], double out[4], double *irradiance)
{
    if (!src || !q || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (src->kind != FC_SOURCE_POINT || !finite3(q) || !(q[2] < 0.0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    const double *p = src->u.point.p;
    const double dz = p[2] - q[2]; /* > 0 */
    const double f = p[2] / dz;    /* S is crossed at the fraction p_z/dz of the way from p to q */
    out[0] = p[0] + (q[0] - p[0]) * f;
    out[1] = p[1] + (q[1] - p[1]) * f;
    out[2] = (q[0] - p[0]) / dz; /* descending by 1 in z moves the ray by a in x */
    out[3] = (q[1] - p[1]) / dz;
    if (irradiance) {
        const double r2 = (q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) + dz * dz;
        /* I·cosθ/r² with r in mm: W/sr·(1/mm²) → W/m² needs 1/FC_MM2_TO_M2 */
        *irradiance = src->u.point.intensity * (dz / sqrt(r2)) / (r2 * FC_MM2_TO_M2);
    }
    return FC_OK;
}

static void flux_of(const fc_source *s, double w, fc_source_flux_info *acc)
{
    double total = 0.0, through = 0.0;
    switch (s->kind) {
    case FC_SOURCE_POINT:
        total = 4.0 * pi * s->u.point.intensity;
        through = 2.0 * pi * s->u.point.intensity;
        break;
    case FC_SOURCE_DISK:
        total = pi * s->u.disk.radiance * pi * s->u.disk.radius * s->u.disk.radius * FC_MM2_TO_M2;
        through = total * 0.5 * (1.0 - s->u.disk.f.n[2]);
        break;
    case FC_SOURCE_RECT:
        total = pi * s->u.rect.radiance * 4.0 * s->u.rect.half_w * s->u.rect.half_h * FC_MM2_TO_M2;
        through = total * 0.5 * (1.0 - s->u.rect.f.n[2]);
        break;
    case FC_SOURCE_PANEL: {
        double sum = 0.0; /* both interpolations integrate to the texel mean times the area */
        const int64_t nt = (int64_t)s->u.panel.cols * s->u.panel.rows;
        for (int64_t i = 0; i < nt; ++i) {
            sum += s->u.panel.texels[i];
        }
        total = pi * s->u.panel.scale * (sum / (double)nt) * 4.0 * s->u.panel.half_w * s->u.panel.half_h * FC_MM2_TO_M2;
        through = total * 0.5 * (1.0 - s->u.panel.f.n[2]);
        break;
    }
    case FC_SOURCE_LED: {
        const double r = s->u.led.radius;
        total = 2.0 * pi * s->u.led.l0 * pi * r * r * FC_MM2_TO_M2 / (s->u.led.exponent + 1.0);
        through = total * led_through_fraction(s);
        break;
    }
    case FC_SOURCE_LIGHTFIELD:
        total = through = lf_flux(s);
        break;
    case FC_SOURCE_SUM:
        for (size_t i = 0; i < s->u.sum.count; ++i) {
            flux_of(s->u.sum.parts[i], w * (s->u.sum.weights ? s->u.sum.weights[i] : 1.0), acc);
        }
        return;
    }
    acc->total_w += w * total;
    acc->through_s_w += w * through;
}

fc_result fc_source_flux(const fc_source *src, fc_source_flux_info *out)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_source_validate(src);
    if (r != FC_OK) {
        return r;
    }
    out->total_w = out->through_s_w = 0.0;
    flux_of(src, 1.0, out);
    return FC_OK;
}
