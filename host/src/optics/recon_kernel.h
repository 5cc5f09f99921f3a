/* Internal: the row kernel of the reconstruction, shared by the whole-array call and the streaming one.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_RECON_KERNEL_H
#define FILTERCAM_OPTICS_RECON_KERNEL_H

#include <stdint.h>

#include "filtercam/reconstruct.h"
#include "optics/recon_plan.h"

/* Everything the row kernel needs, shared read-only by all threads (plus per-thread scratch). */
typedef struct recon_ctx {
    const fc_scan_geometry *g;
    const fc_recon_params *p;
    const float *c; /* coefficient images (E itself for the box sensor basis, else scratch) */
    int64_t cs[4];
    const float *v; /* variance images or NULL */
    int64_t vs[4];
    fc_view4f_mut *out, *out_var;
    recon_axis ax, ay;
    double *a2, *b2; /* a_i², b_j² at the pixel centres */
    int inline_g;    /* approximate mode with box sensor basis: divide by G0 of the source pixel */
    double *scratch; /* per worker: acc[W], accv[W] */
    const float *e;  /* deconvolution input (non-box sensor basis) */
    int64_t es[4];
    float *cbuf; /* deconvolution output: nx·ny·H·W */
    recon_band bx, by;
    int32_t ring;           /* streaming: head row m of c and v sits in slot m % ring (0: the whole scan) */
    int32_t p_begin, p_end; /* output positions P of the parallel loop over sensor rows */
} recon_ctx;

/** Check the parameters against the geometry. */
fc_result recon_check_params(const fc_scan_geometry *g, const fc_recon_params *p);

/** Plans, direction tables, per-thread scratch (and the sensor deconvolution factors) of x, for g and p. */
fc_result recon_ctx_init(recon_ctx *x, const fc_scan_geometry *g, const fc_recon_params *p);

/** Free what recon_ctx_init() allocated (safe on a zeroed or partly initialised context). */
void recon_ctx_free(recon_ctx *x);

/** parallel_fn: sensor row `index` of every output image (P, Q) with P in [p_begin, p_end). */
void recon_row(void *ctx, int64_t index, int32_t worker);

/** parallel_fn: sensor-basis coefficients of head index = m·ny + n from x->e (strides x->es) into
 *  x->cbuf + index·height·width. */
void recon_deconvolve_head(void *ctx, int64_t index, int32_t worker);

#endif
