/* Internal: the row kernel of the reconstruction, shared by the whole-array call and the streaming one.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_RECON_KERNEL_H
#define FILTERCAM_OPTICS_RECON_KERNEL_H

#include <stdint.h>

#include "filtercam/reconstruct.h"
#include "filtercam/reconstruct_stream.h"
#include "optics/recon_plan.h"
#include "optics/recon_sum.h"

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
    float *ginv;     /* 1/G0 = d²·(1 + a_i² + b_j²)² of every pixel, H × W */
    int inline_g;    /* approximate mode with box sensor basis: divide by G0 of the source pixel */
    double *scratch; /* per worker: the deconvolution's line, max(W, H) */
    recon_src *srcs; /* per worker: the source rows of one output row, max_srcs */
    int32_t max_srcs;
    recon_sum_fn sum;         /* the inner sum for this CPU */
    int32_t *row_shift;       /* per output position Q: output row = t + row_shift[Q] (recon_row) */
    int32_t t_first, t_count; /* the range of t that covers every output row */
    int32_t x_heads;          /* the most heads along x that one output position sums */
    const float *e;           /* deconvolution input (non-box sensor basis) */
    int64_t es[4];
    float *cbuf; /* deconvolution output: nx·ny·H·W */
    recon_band bx, by;
    int32_t ring;                  /* streaming: head row m is rows[m % ring] (0: the whole scan, in c and v) */
    const fc_view3f *rows, *vrows; /* streaming: per ring slot, images [n − n_first][row][col] and variances */
    int32_t n_first;               /* streaming: the head column at index 0 of rows[] */
    int32_t p_begin, p_end;        /* output positions P of the parallel loop; out[P − p_begin] receives P */
    int32_t q_begin, q_end;        /* output positions Q of that loop; out[·][Q − q_begin] receives Q */
} recon_ctx;

/** Check the parameters against the geometry. */
fc_result recon_check_params(const fc_scan_geometry *g, const fc_recon_params *p);

/** Plans, direction tables, per-thread scratch (and the sensor deconvolution factors) of x, for g and p. */
fc_result recon_ctx_init(recon_ctx *x, const fc_scan_geometry *g, const fc_recon_params *p);

/** Free what recon_ctx_init() allocated (safe on a zeroed or partly initialised context). */
void recon_ctx_free(recon_ctx *x);

/** fc_reconstruct() with the inner sum `sum` (NULL: the one for this CPU; tests run each kernel the CPU has). */
fc_result recon_whole(const fc_scan_geometry *g, const fc_recon_params *p, const fc_view4f *e, const fc_view4f *e_var,
                      fc_view4f_mut *out, fc_view4f_mut *out_var, recon_sum_fn sum);

/** Items of the parallel loop over sensor rows: blocks of consecutive values of t (recon_row). */
int64_t recon_row_blocks(const recon_ctx *x);

/** parallel_fn: block `index` of t: output row t + row_shift[Q] of every output image (P, Q), P in [p_begin, p_end). */
void recon_row(void *ctx, int64_t index, int32_t worker);

/** parallel_fn: sensor-basis coefficients of head index = m·ny + n from x->e (strides x->es) into
 *  x->cbuf + index·height·width. */
void recon_deconvolve_head(void *ctx, int64_t index, int32_t worker);

#endif
