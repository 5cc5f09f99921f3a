/* Streaming light-field reconstruction: head rows in as they arrive, finished light-field rows out, in memory
 * independent of the number of head rows. Bit-identical to fc_reconstruct(). docs/reconstruction.md.
 * SPDX-License-Identifier: MIT
 *
 * A "head row" m is the ny images E[m][0..ny)[row][col] of one gantry pass along y (shape (ny, height, width));
 * an output row P is L[P][0..out_ny)[j][i] (shape (out_ny, height, width)). Output row P needs the head rows whose
 * basis weight Φ(x_P/h − m) is non-zero; the stream keeps only those (a ring of at most the basis support + 1
 * head rows) and hands out row P as soon as its last head row has been pushed:
 *
 *     fc_recon_stream *s; fc_recon_stream_open(&g, &p, with_variance, &s, err, sizeof err);
 *     for m in 0 .. nx−1:  fc_recon_stream_push(s, &row_m, with_variance ? &var_m : NULL);
 *                          while (fc_recon_stream_pop(s, &out, &out_var, &P) == FC_OK && P >= 0) use(P, out);
 *     fc_recon_stream_close(s);
 */
#ifndef FILTERCAM_RECONSTRUCT_STREAM_H
#define FILTERCAM_RECONSTRUCT_STREAM_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/reconstruct.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A read-only 3D float32 array: element [i0][i1][i2] at data[Σ_k i_k·stride[k]] (strides in elements). */
typedef struct fc_view3f {
    const float *data;
    int64_t shape[3];
    int64_t stride[3];
} fc_view3f;

/** A writable 3D float32 array (same addressing). */
typedef struct fc_view3f_mut {
    float *data;
    int64_t shape[3];
    int64_t stride[3];
} fc_view3f_mut;

typedef struct fc_recon_stream fc_recon_stream;

/** Prepare a stream for geometry g and parameters p (as for fc_reconstruct()); with_variance: pushes carry a
 *  variance row and pops produce one. All memory is allocated here (none per row). err (may be NULL) receives
 *  what was wrong. */
FC_API fc_result fc_recon_stream_open(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance,
                                      fc_recon_stream **out, char *err, size_t errlen);

/** The same for output rows [row_begin, row_end) only (0 ≤ begin < end ≤ out_nx): a slab of the light field,
 *  bit-identical to those rows of the whole call; it takes the head rows fc_recon_stream_heads() reports. */
FC_API fc_result fc_recon_stream_open_rows(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance,
                                           int32_t row_begin, int32_t row_end, fc_recon_stream **out, char *err,
                                           size_t errlen);

/** The head rows [*first, *end) the stream takes, in order (all nx for fc_recon_stream_open()). */
FC_API fc_result fc_recon_stream_heads(const fc_recon_stream *s, int32_t *first, int32_t *end);

/** Head rows the stream holds at most (its memory is this × ny·height·width floats, twice with variance). */
FC_API int32_t fc_recon_stream_ring(const fc_recon_stream *s);

/** Hand in the next head row (m = first + number pushed so far), shape (ny, height, width); var: its variance (required
 *  iff opened with variance). The data is copied (or deconvolved) into the ring: the caller's buffer is free on
 *  return. FC_ERR_STATE if all its head rows were pushed, or if a ready output row must be popped first (its head rows
 *  would be overwritten). */
FC_API fc_result fc_recon_stream_push(fc_recon_stream *s, const fc_view3f *e, const fc_view3f *var);

/** If the next output row is ready, write it into out (shape (out_ny, height, width), any strides; out_var too
 *  when opened with variance, else NULL) and set *row to its index P; otherwise write nothing and set *row = −1
 *  (more head rows are needed, or all rows were popped). */
FC_API fc_result fc_recon_stream_pop(fc_recon_stream *s, fc_view3f_mut *out, fc_view3f_mut *out_var, int32_t *row);

/** What the last failed push or pop of s found wrong ("" if none). */
FC_API const char *fc_recon_stream_error(const fc_recon_stream *s);

/** Free the stream (NULL is fine). */
FC_API void fc_recon_stream_close(fc_recon_stream *s);

#ifdef __cplusplus
}
#endif
#endif
