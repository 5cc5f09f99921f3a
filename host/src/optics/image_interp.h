/* Images of piecewise-smooth functions computed exactly at a few pixels and interpolated in between, with every
 * interpolated cell checked against exact pixels (docs/forward-model.md §8).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_IMAGE_INTERP_H
#define FILTERCAM_OPTICS_IMAGE_INTERP_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

/** The exact value of pixel (column i, row j). */
typedef double (*pixel_value_fn)(const void *ctx, int32_t i, int32_t j);

/** Known lines where the image is not smooth: columns x[0..nx) and rows y[0..ny) in pixel-index units (pixel k's
 *  centre at k). Top-level cells end at them (rounded), so that a cell does not straddle one. */
typedef struct interp_cuts {
    const double *x, *y;
    size_t nx, ny;
} interp_cuts;

/** Fill out[j·width + i] for the width × height image of fn: exactly at a tensor lattice of Chebyshev–Lobatto
 *  pixels per cell, degree-6 interpolation in between, accepted per cell only when 16 further exact pixels agree
 *  with the interpolant to tol_rel·max|lattice values|, else the cell is split, down to cells computed pixel by
 *  pixel. max_span: largest allowed distance between lattice pixels (≥ 1; the scale of the function's pieces).
 *  tol_rel = 0 computes every pixel. Deterministic for any thread count. FC_ERR_NO_MEMORY if scratch fails.
 *  density (may be NULL): when fn(i, j) is the average over pixel (i, j) of a function whose value at the pixel's
 *  centre is density(i, j), cells interpolate the density instead (lattice and checks) and output the exact
 *  average of the interpolant over each pixel; cells that fail down to the fallbacks still compute fn.
 *  cuts (may be NULL): see interp_cuts; those closer than a minimal cell to another or to an edge are ignored. */
fc_result image_interpolated(int32_t width, int32_t height, pixel_value_fn fn, pixel_value_fn density, const void *ctx,
                             double tol_rel, int32_t max_span, int32_t threads, const interp_cuts *cuts, double *out);

#endif
