/* Internals of the forward model and the ground truth: the prepared head, flattened sources, worker threads.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_FORWARD_INTERNAL_H
#define FILTERCAM_OPTICS_FORWARD_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/forward.h"
#include "optics/integrate.h"

/** A source of a flattened sum with its accumulated weight. */
typedef struct fc_leaf {
    const fc_source *src;
    double w;
} fc_leaf;

/** One head of one scan, validated and prepared. */
typedef struct fc_head_ctx {
    fc_scan_geometry g;
    double xm, yn;    /**< filter centre on S */
    fc_axis_w kx, ky; /**< the filter as axis weights (not PINHOLE) */
    int pinhole;
    fc_quad quad; /**< rule on the filter / emitter pieces */
    fc_quad sub;  /**< rule on the pixel (forward model) */
    fc_quad pix;  /**< rule on the smooth pieces of a pixel (ground truth): min(order, 4) nodes */
    fc_forward_options opt;
    fc_leaf leaves[FC_FORWARD_MAX_LEAVES];
    size_t nleaves;
} fc_head_ctx;

/** Validate everything and prepare h (flattening the source). */
fc_result head_ctx_init(fc_head_ctx *h, const fc_source *src, const fc_scan_geometry *g, int32_t m, int32_t n,
                        const fc_head_filter *filter, const fc_forward_options *opt);

/** One head's image of a scan: fn(ctx, m, n, image, image_len). */
typedef fc_result (*fc_head_fn)(const void *ctx, int32_t m, int32_t n, double *img, size_t img_len);

/** Validate g and out_len (≥ nx·ny·width·height) and call fn for every head, image (m, n) at
 *  out + ((m·ny + n)·height·width). */
fc_result scan_heads(const fc_scan_geometry *g, double *out, size_t out_len, fc_head_fn fn, const void *ctx);

/** The value of one pixel, sensor rectangle r, of a prepared head. */
typedef double (*head_pixel_fn)(const fc_head_ctx *h, const double r[4], const void *ctx);

/** A head's image with its pixel function (the context of head_render()). */
typedef struct head_image {
    const fc_head_ctx *h;
    head_pixel_fn fn, density;
    const void *ctx;
} head_image;

/** The width × height image of fn into out: every pixel, or (h->opt.image_tol > 0, not a pinhole) adaptive
 *  interpolation between exact pixels (image_interp.h), on h->opt.threads threads. density (may be NULL): the
 *  function at the centre of r whose average over r fn is; interpolated cells then take the pixel averages of its
 *  interpolant (docs/forward-model.md §8). */
fc_result head_render(const fc_head_ctx *h, head_pixel_fn fn, head_pixel_fn density, const void *ctx, double *out);

/** Up to cap shadow lines of the head's leaves along axis (0: columns, 1: rows) into out, in pixel-index units
 *  (shadow_lines.c); returns how many. None behind a pinhole. */
size_t shadow_lines(const fc_head_ctx *h, int axis, double *out, size_t cap);

/** Filter value Φ′ (or T) at the filter-plane point (x, y). */
static inline double head_filter_value(const fc_head_ctx *h, double x, double y)
{
    return axis_value(&h->kx, x) * axis_value(&h->ky, y);
}

/** Sensor-local pixel rectangle [s0, s1] × [t0, t1] of pixel (i, j). */
void head_pixel_rect(const fc_head_ctx *h, int32_t i, int32_t j, double r[4]);

/** Point source, filtered: E at sensor point (s, t). */
double point_irradiance(const fc_head_ctx *h, const fc_source *pt, double s, double t);

/** Point source: E averaged over the sensor rectangle r (filtered, or pinhole when h->pinhole). */
double point_pixel_average(const fc_head_ctx *h, const fc_source *pt, const double r[4]);

/** Extended source (not a point, not a sum), filtered: E at sensor point (s, t). */
double extended_irradiance(const fc_head_ctx *h, const fc_source *src, double s, double t);

/** Extended source through the pinhole: G·L averaged over the sensor rectangle r. */
double extended_pinhole_average(const fc_head_ctx *h, const fc_source *src, const double r[4]);

/** Ground truth of one leaf for the sensor rectangle r (sensor-local), exact or approximate mode. */
double gt_emitter_pixel(const fc_head_ctx *h, const fc_source *src, const double r[4], int approx);
/** The density of gt_emitter_pixel at the sensor point (s, t): its pixel average is the ground truth. */
double gt_emitter_point(const fc_head_ctx *h, const fc_source *src, double s, double t, int approx);
double gt_filter_pixel(const fc_head_ctx *h, const fc_source *src, const double r[4], int approx);

#endif
