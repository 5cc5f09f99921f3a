/* The forward model's public entry points: irradiance at a sensor point, sensor images, whole scans.
 * SPDX-License-Identifier: MIT */
#include <math.h>

#include "optics/forward_internal.h"

/* Bisection depth limit of the adaptive pixel average (each level splits a cell into four). */
#define PIXEL_MAX_DEPTH 6

double extended_irradiance(const fc_head_ctx *h, const fc_source *src, double s, double t)
{
    const double q[3] = {h->xm + s, h->yn + t, -h->g.d};
    fc_fam fam;
    fam_init(&fam, q, 0.0);
    fc_slicer sl;
    slicer_init(&sl, src, &fam);
    const fc_kernel k = {h->kx, h->ky, 1, h->g.d};
    return integrate_family(&sl, &k, &h->quad);
}

double extended_pinhole_average(const fc_head_ctx *h, const fc_source *src, const double r[4])
{
    const double c[3] = {h->xm, h->yn, 0.0};
    fc_fam fam;
    fam_init(&fam, c, -h->g.d); /* rays through the pinhole; u, v = world x, y on the sensor plane */
    fc_slicer sl;
    slicer_init(&sl, src, &fam);
    fc_kernel k = {.use_g = 1, .d = h->g.d};
    axis_box(&k.ku, h->xm + r[0], h->xm + r[1], 1.0 / (r[1] - r[0]));
    axis_box(&k.kv, h->yn + r[2], h->yn + r[3], 1.0 / (r[3] - r[2]));
    return integrate_family(&sl, &k, &h->quad);
}

/* Gauss–Legendre (sub_order²) integral of the filtered irradiance over the rectangle r. */
static double pixel_rule(const fc_head_ctx *h, const fc_source *src, const double r[4])
{
    const fc_quad *q = &h->sub;
    const double cs = 0.5 * (r[0] + r[1]), hs = 0.5 * (r[1] - r[0]);
    const double ct = 0.5 * (r[2] + r[3]), ht = 0.5 * (r[3] - r[2]);
    double sum = 0.0;
    for (int32_t i = 0; i < q->n; ++i) {
        for (int32_t j = 0; j < q->n; ++j) {
            sum += q->w[i] * q->w[j] * extended_irradiance(h, src, cs + hs * q->x[i], ct + ht * q->x[j]);
        }
    }
    return sum * hs * ht;
}

/* Quadtree refinement of the pixel integral until parent and children agree to tol_abs. */
static double pixel_adaptive(const fc_head_ctx *h, const fc_source *src, const double r[4], double whole,
                             double tol_abs, int depth)
{
    const double ms = 0.5 * (r[0] + r[1]), mt = 0.5 * (r[2] + r[3]);
    const double q[4][4] = {{r[0], ms, r[2], mt}, {ms, r[1], r[2], mt}, {r[0], ms, mt, r[3]}, {ms, r[1], mt, r[3]}};
    double part[4], sum = 0.0;
    for (int k = 0; k < 4; ++k) {
        sum += part[k] = pixel_rule(h, src, q[k]);
    }
    if (depth >= PIXEL_MAX_DEPTH || depth >= h->opt.max_depth || fabs(sum - whole) <= tol_abs) {
        return sum;
    }
    sum = 0.0;
    for (int k = 0; k < 4; ++k) {
        sum += pixel_adaptive(h, src, q[k], part[k], 0.25 * tol_abs, depth + 1);
    }
    return sum;
}

/* One leaf's irradiance at the centre of the sensor rectangle r (behind a filter, not a pinhole). */
static double leaf_centre(const fc_head_ctx *h, const fc_source *src, const double r[4])
{
    const double sc = 0.5 * (r[0] + r[1]), tc = 0.5 * (r[2] + r[3]);
    return src->kind == FC_SOURCE_POINT ? point_irradiance(h, src, sc, tc) : extended_irradiance(h, src, sc, tc);
}

/* One leaf's pixel value (centre sample or area average) for the sensor rectangle r. */
static double leaf_pixel(const fc_head_ctx *h, const fc_source *src, const double r[4])
{
    const double area = (r[1] - r[0]) * (r[3] - r[2]);
    const double sc = 0.5 * (r[0] + r[1]), tc = 0.5 * (r[2] + r[3]);
    const int average = h->opt.pixel == FC_PIXEL_AVERAGE;
    if (src->kind == FC_SOURCE_POINT) {
        return average ? point_pixel_average(h, src, r) : leaf_centre(h, src, r);
    }
    if (h->pinhole) {
        if (average) {
            return extended_pinhole_average(h, src, r);
        }
        const double d = h->g.d, a = sc / d, b = tc / d, c2 = 1.0 / (1.0 + a * a + b * b);
        double l = 0.0;
        (void)fc_source_radiance(src, h->xm, h->yn, a, b, &l);
        return c2 * c2 / (d * d) * l;
    }
    if (!average) {
        return leaf_centre(h, src, r);
    }
    const double whole = pixel_rule(h, src, r);
    if (!(h->opt.tol > 0.0)) {
        return whole / area;
    }
    return pixel_adaptive(h, src, r, whole, h->opt.tol * fabs(whole), 1) / area;
}

typedef double (*leaf_fn)(const fc_head_ctx *h, const fc_source *src, const double r[4]);

/* Σ w·leaf(r) over the leaves of the source. */
static double leaves_sum(const fc_head_ctx *h, const double r[4], leaf_fn leaf)
{
    double sum = 0.0;
    for (size_t k = 0; k < h->nleaves; ++k) {
        if (h->leaves[k].w == 0.0) {
            continue;
        }
        sum += h->leaves[k].w * leaf(h, h->leaves[k].src, r);
    }
    return sum;
}

static double pixel_value(const fc_head_ctx *h, const double r[4])
{
    return leaves_sum(h, r, leaf_pixel);
}

/* A point source behind a pinhole is a delta on the sensor: only pixel averages exist. */
static fc_result check_pinhole_points(const fc_head_ctx *h, int centre)
{
    if (!h->pinhole || !centre) {
        return FC_OK;
    }
    for (size_t k = 0; k < h->nleaves; ++k) {
        if (h->leaves[k].src->kind == FC_SOURCE_POINT) {
            return FC_ERR_UNSUPPORTED;
        }
    }
    return FC_OK;
}

fc_result fc_forward_irradiance_at(const fc_source *src, const fc_scan_geometry *geom, int32_t m, int32_t n,
                                   const fc_head_filter *filter, const fc_forward_options *opt, double s, double t,
                                   double *irradiance)
{
    if (!irradiance) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_head_ctx h;
    fc_result r = head_ctx_init(&h, src, geom, m, n, filter, opt);
    if (r == FC_OK) {
        r = check_pinhole_points(&h, 1);
    }
    if (r != FC_OK) {
        return r;
    }
    if (!isfinite(s) || !isfinite(t)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    h.opt.pixel = FC_PIXEL_CENTRE;
    const double eps[4] = {s - 0.5, s + 0.5, t - 0.5, t + 0.5}; /* a unit rectangle centred on (s, t) */
    *irradiance = pixel_value(&h, eps);
    return FC_OK;
}

static double image_pixel(const fc_head_ctx *h, const double r[4], const void *ctx)
{
    (void)ctx;
    return pixel_value(h, r);
}

/* The density of a pixel average: the irradiance at the pixel's centre. */
static double image_density(const fc_head_ctx *h, const double r[4], const void *ctx)
{
    (void)ctx;
    return leaves_sum(h, r, leaf_centre);
}

/* The image of a prepared head into out (width·height values). */
static fc_result render(const fc_head_ctx *h, double *out)
{
    fc_result r = check_pinhole_points(h, h->opt.pixel == FC_PIXEL_CENTRE);
    if (r != FC_OK) {
        return r;
    }
    /* plain pixel averages (no adaptive refinement) of a filtered image interpolate the irradiance itself */
    const int density = h->opt.pixel == FC_PIXEL_AVERAGE && !h->pinhole && !(h->opt.tol > 0.0);
    return head_render(h, image_pixel, density ? image_density : NULL, NULL, out);
}

fc_result fc_forward_image(const fc_source *src, const fc_scan_geometry *geom, int32_t m, int32_t n,
                           const fc_head_filter *filter, const fc_forward_options *opt, double *out, size_t out_len)
{
    if (!out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_head_ctx h;
    fc_result r = head_ctx_init(&h, src, geom, m, n, filter, opt);
    if (r != FC_OK) {
        return r;
    }
    if (out_len < (size_t)geom->width * (size_t)geom->height) {
        return FC_ERR_CAPACITY;
    }
    return render(&h, out);
}

typedef struct scan_job {
    const fc_source *src;
    const fc_scan_geometry *geom;
    const fc_head_filter *filter;
    const fc_forward_options *opt;
} scan_job;

static fc_result scan_head(const void *ctx, int32_t m, int32_t n, double *img, size_t len)
{
    const scan_job *j = ctx;
    return fc_forward_image(j->src, j->geom, m, n, j->filter, j->opt, img, len);
}

fc_result fc_forward_scan(const fc_source *src, const fc_scan_geometry *geom, const fc_head_filter *filter,
                          const fc_forward_options *opt, double *out, size_t out_len)
{
    const scan_job job = {src, geom, filter, opt};
    return scan_heads(geom, out, out_len, scan_head, &job);
}
