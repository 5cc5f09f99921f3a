/* Ground-truth projection L̃ of a source: public entry point, per-pixel dispatch over the flattened source.
 * SPDX-License-Identifier: MIT
 *
 * Independent of the forward-irradiance path: planar emitters are integrated over their own surface with the
 * two-cosine kernel (groundtruth_emitter.c), light fields and point sources over the filter with the pixel
 * inside (groundtruth_filter.c); neither uses the slicer or the family integral of the forward model.
 */
#include "optics/forward_internal.h"

/* Integrated over the filter (groundtruth_filter.c), not over an emitter surface. */
static int on_filter(const fc_source *src)
{
    return src->kind == FC_SOURCE_POINT || src->kind == FC_SOURCE_LIGHTFIELD;
}

static double gt_pixel(const fc_head_ctx *h, const double r[4], const void *ctx)
{
    const int approx = *(const int *)ctx;
    double sum = 0.0;
    for (size_t k = 0; k < h->nleaves; ++k) {
        const fc_leaf *l = &h->leaves[k];
        if (l->w == 0.0) {
            continue;
        }
        sum +=
            l->w * (on_filter(l->src) ? gt_filter_pixel(h, l->src, r, approx) : gt_emitter_pixel(h, l->src, r, approx));
    }
    return sum;
}

/* The density of gt_pixel at the centre of r (emitters only: their inner integral over the pixel is smooth). */
static double gt_density(const fc_head_ctx *h, const double r[4], const void *ctx)
{
    const int approx = *(const int *)ctx;
    const double s = 0.5 * (r[0] + r[1]), t = 0.5 * (r[2] + r[3]);
    double sum = 0.0;
    for (size_t k = 0; k < h->nleaves; ++k) {
        if (h->leaves[k].w != 0.0) {
            sum += h->leaves[k].w * gt_emitter_point(h, h->leaves[k].src, s, t, approx);
        }
    }
    return sum;
}

fc_result fc_ground_truth_image(const fc_source *src, const fc_scan_geometry *geom, int32_t m, int32_t n,
                                const fc_head_filter *filter, fc_gt_mode mode, const fc_forward_options *opt,
                                double *out, size_t out_len)
{
    if (!out || !filter) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (filter->scaling == FC_FILTER_PINHOLE || (mode != FC_GT_EXACT && mode != FC_GT_APPROX)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_head_ctx h;
    fc_result r = head_ctx_init(&h, src, geom, m, n, filter, opt);
    if (r != FC_OK) {
        return r;
    }
    if (out_len < (size_t)geom->width * (size_t)geom->height) {
        return FC_ERR_CAPACITY;
    }
    const int approx = mode == FC_GT_APPROX;
    int emitters = !(h.opt.tol > 0.0); /* plain emitter sums interpolate the density (docs/forward-model.md §8) */
    for (size_t k = 0; k < h.nleaves; ++k) {
        emitters = emitters && !on_filter(h.leaves[k].src);
    }
    return head_render(&h, gt_pixel, emitters ? gt_density : NULL, &approx, out);
}

typedef struct gt_scan_job {
    const fc_source *src;
    const fc_scan_geometry *geom;
    const fc_head_filter *filter;
    fc_gt_mode mode;
    const fc_forward_options *opt;
} gt_scan_job;

static fc_result gt_head(const void *ctx, int32_t m, int32_t n, double *img, size_t len)
{
    const gt_scan_job *j = ctx;
    return fc_ground_truth_image(j->src, j->geom, m, n, j->filter, j->mode, j->opt, img, len);
}

fc_result fc_ground_truth_scan(const fc_source *src, const fc_scan_geometry *geom, const fc_head_filter *filter,
                               fc_gt_mode mode, const fc_forward_options *opt, double *out, size_t out_len)
{
    const gt_scan_job job = {src, geom, filter, mode, opt};
    return scan_heads(geom, out, out_len, gt_head, &job);
}
