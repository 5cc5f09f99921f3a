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
 *
 * Memory independent of the grid in both directions: a TILE of the light field (output rows [row_begin, row_end) ×
 * output columns [col_begin, col_end), fc_recon_stream_open_tile()) takes only the head columns its basis support
 * needs, so its ring holds (support + 1) × (its head columns) images whatever nx and ny are; tiles of a fixed size
 * cover any grid, each bit-identical to its part of the whole call (docs/reconstruction.md §2).
 * No copy: fc_recon_stream_push_borrowed() reads the caller's row in place instead of copying it into the ring.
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

/** A tile: output rows [row_begin, row_end) × output columns [col_begin, col_end) (0 ≤ col_begin < col_end ≤
 *  out_ny). It takes the head rows fc_recon_stream_heads() reports, each with only the head columns
 *  fc_recon_stream_head_columns() reports (a pushed row has shape (n_end − n_first, height, width): images
 *  E[m][n_first..n_end)); a popped row has shape (col_end − col_begin, height, width): L[P][col_begin..col_end).
 *  Bit-identical to those elements of the whole call. */
FC_API fc_result fc_recon_stream_open_tile(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance,
                                           int32_t row_begin, int32_t row_end, int32_t col_begin, int32_t col_end,
                                           fc_recon_stream **out, char *err, size_t errlen);

/** The head rows [*first, *end) the stream takes, in order (all nx for fc_recon_stream_open()). */
FC_API fc_result fc_recon_stream_heads(const fc_recon_stream *s, int32_t *first, int32_t *end);

/** The head columns [*first, *end) every pushed row holds: [0, ny) for fc_recon_stream_open() and _open_rows(),
 *  those the tile's output columns need (at least one) for fc_recon_stream_open_tile(). */
FC_API fc_result fc_recon_stream_head_columns(const fc_recon_stream *s, int32_t *first, int32_t *end);

/** Head rows the stream holds at most: its copies take this × (head columns)·height·width floats (twice with
 *  variance), allocated at the first fc_recon_stream_push(); a stream fed only by fc_recon_stream_push_borrowed()
 *  with the box sensor basis holds none. */
FC_API int32_t fc_recon_stream_ring(const fc_recon_stream *s);

/** Hand in the next head row (m = first + number pushed so far), shape (head columns, height, width) — (ny, height,
 *  width) unless a tile; var: its variance (required iff opened with variance). The data is copied (or deconvolved)
 *  into the ring: the caller's buffer is free on return. FC_ERR_STATE if all its head rows were pushed, or if a ready
 *  output row must be popped first (its head rows would be overwritten). */
FC_API fc_result fc_recon_stream_push(fc_recon_stream *s, const fc_view3f *e, const fc_view3f *var);

/** The same without the copy: the stream keeps the views and reads e and var in place until head row m + ring has
 *  been pushed or the stream is closed — keep them allocated and unchanged until then (the last
 *  fc_recon_stream_ring() rows pushed). A non-box sensor basis deconvolves into the ring as fc_recon_stream_push()
 *  does. */
FC_API fc_result fc_recon_stream_push_borrowed(fc_recon_stream *s, const fc_view3f *e, const fc_view3f *var);

/** If the next output row is ready, write it into out (shape (out_ny, height, width), or (col_end − col_begin, …) for a
 *  tile, any strides; out_var too
 *  when opened with variance, else NULL) and set *row to its index P; otherwise write nothing and set *row = −1
 *  (more head rows are needed, or all rows were popped). */
FC_API fc_result fc_recon_stream_pop(fc_recon_stream *s, fc_view3f_mut *out, fc_view3f_mut *out_var, int32_t *row);

/** Compute `rows` output rows together in fc_recon_stream_pop_block() (1 ≤ rows ≤ the rows the stream makes; before
 *  the first push): each head row is then read once per block instead of once per output row that needs it — the
 *  whole-array call's memory traffic — for a ring of that many more head rows (fc_recon_stream_ring() grows by
 *  about rows − 1). */
FC_API fc_result fc_recon_stream_set_batch(fc_recon_stream *s, int32_t rows);

/** If the next block of output rows (the batch, fewer at the end) is ready, write it into out (shape (batch, out_ny or
 *  the tile's columns, height, width), any strides; out_var likewise when opened with variance, else NULL): row
 *  *first + k into out[k], k < *count. Otherwise write nothing and set *count = 0. */
FC_API fc_result fc_recon_stream_pop_block(fc_recon_stream *s, fc_view4f_mut *out, fc_view4f_mut *out_var,
                                           int32_t *first, int32_t *count);

/** What the last failed push or pop of s found wrong ("" if none). */
FC_API const char *fc_recon_stream_error(const fc_recon_stream *s);

/** Free the stream (NULL is fine). */
FC_API void fc_recon_stream_close(fc_recon_stream *s);

#ifdef __cplusplus
}
#endif
#endif
