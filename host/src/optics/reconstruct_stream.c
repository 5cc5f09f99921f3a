/* Streaming reconstruction: a ring of head rows feeding the row kernel of fc_reconstruct() (docs/reconstruction.md).
 * SPDX-License-Identifier: MIT
 *
 * Head row m is the view rows[m % ring]: the ring's own copy (slot m % ring, laid out [n][row][col]) or, pushed
 * borrowed, the caller's array itself. The kernel (recon_row) reads it through the same plan and in the same order
 * as the whole-array call, so every output element is bit-identical; a tile (output columns [col_begin, col_end))
 * takes only the head columns [n_first, n_end) those need, stored from index 0.
 */
#include "filtercam/reconstruct_stream.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "optics/parallel.h"
#include "optics/recon_kernel.h"

struct fc_recon_stream {
    fc_scan_geometry g;
    fc_recon_params p;
    recon_ctx x;
    int with_var;
    int32_t ring;
    float *slots, *vslots;      /* the ring's own copies: ring × ncols × height × width each (at the first copy) */
    fc_view3f *rows, *vrows;    /* per slot: the head row the kernel reads (a slot above, or the caller's row) */
    int32_t pushed;             /* index of the next head row to receive */
    int32_t head_end;           /* one past the last head row taken */
    int32_t head_first;         /* the first head row taken */
    int32_t npushed;            /* head rows received */
    int32_t next, row_end;      /* next output row to pop, one past the last */
    int32_t batch;              /* output rows fc_recon_stream_pop_block() computes together */
    int32_t col_begin, col_end; /* the output columns Q of every popped row */
    int32_t n_first, n_end;     /* the head columns n of every pushed row */
    int32_t *first, *last;      /* per output row: first and last head row it needs (last = −1: none) */
    fc_view4f_mut out4, outv4;
    char err[160];
};

static void set_error(char *buf, size_t len, const char *fmt, ...)
{
    if (!buf || !len) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(buf, len, fmt, ap);
    va_end(ap);
}

const char *fc_recon_stream_error(const fc_recon_stream *s)
{
    return s ? s->err : "no stream";
}

int32_t fc_recon_stream_ring(const fc_recon_stream *s)
{
    return s ? s->ring : 0;
}

void fc_recon_stream_close(fc_recon_stream *s)
{
    if (!s) {
        return;
    }
    recon_ctx_free(&s->x);
    free(s->slots);
    free(s->vslots);
    free(s->rows);
    free(s->vrows);
    free(s->first);
    free(s->last);
    free(s);
}

/* Head-row range of every output row from the x-axis plan, the ring size it implies for rows [next, row_end) and
 * the head rows those take, [pushed, head_end). */
static int32_t plan_ranges(fc_recon_stream *s)
{
    int32_t ring = 1, lo_all = s->g.nx, hi_all = -1;
    for (int32_t P = 0; P < s->p.out_nx; ++P) {
        int32_t lo = s->g.nx, hi = -1;
        for (int32_t k = 0; k < s->x.ax.nterms[P]; ++k) {
            const int32_t m = s->x.ax.terms[(size_t)P * RECON_MAX_TERMS + (size_t)k].head;
            if (m < lo) {
                lo = m;
            }
            if (m > hi) {
                hi = m;
            }
        }
        s->first[P] = hi < 0 ? s->g.nx : lo;
        s->last[P] = hi;
        if (P < s->next || P >= s->row_end || hi < 0) {
            continue;
        }
        if (hi - lo + 1 > ring) {
            ring = hi - lo + 1;
        }
        if (lo < lo_all) {
            lo_all = lo;
        }
        if (hi > hi_all) {
            hi_all = hi;
        }
    }
    s->head_first = s->pushed = hi_all < 0 ? 0 : lo_all;
    s->head_end = hi_all + 1 > s->pushed ? hi_all + 1 : s->pushed;
    return ring;
}

/* The last head row output rows [P, P + n) need (−1: none). */
static int32_t last_of(const fc_recon_stream *s, int32_t P, int32_t n)
{
    int32_t hi = -1;
    for (int32_t k = P; k < P + n && k < s->row_end; ++k) {
        hi = s->last[k] > hi ? s->last[k] : hi;
    }
    return hi;
}

/* The ring that holds every head row of any `batch` consecutive output rows at once. */
static int32_t ring_for(const fc_recon_stream *s, int32_t batch)
{
    int32_t ring = 1;
    for (int32_t P = s->next; P < s->row_end; ++P) {
        const int32_t hi = last_of(s, P, batch);
        if (s->last[P] >= 0 && hi - s->first[P] + 1 > ring) {
            ring = hi - s->first[P] + 1;
        }
    }
    return ring;
}

/* The head columns [n_first, n_end) the output columns [col_begin, col_end) need, from the y-axis plan (at least
 * one column, so that a pushed row is never empty). */
static void plan_columns(fc_recon_stream *s)
{
    int32_t lo = s->g.ny, hi = -1;
    for (int32_t Q = s->col_begin; Q < s->col_end; ++Q) {
        for (int32_t k = 0; k < s->x.ay.nterms[Q]; ++k) {
            const int32_t n = s->x.ay.terms[(size_t)Q * RECON_MAX_TERMS + (size_t)k].head;
            lo = n < lo ? n : lo;
            hi = n > hi ? n : hi;
        }
    }
    s->n_first = hi < 0 ? 0 : lo;
    s->n_end = hi < 0 ? 1 : hi + 1;
}

fc_result fc_recon_stream_heads(const fc_recon_stream *s, int32_t *first, int32_t *end)
{
    if (!s || !first || !end) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *first = s->head_first;
    *end = s->head_end;
    return FC_OK;
}

fc_result fc_recon_stream_head_columns(const fc_recon_stream *s, int32_t *first, int32_t *end)
{
    if (!s || !first || !end) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *first = s->n_first;
    *end = s->n_end;
    return FC_OK;
}

fc_result fc_recon_stream_open(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance,
                               fc_recon_stream **out, char *err, size_t errlen)
{
    if (!p) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_recon_stream_open_rows(g, p, with_variance, 0, p->out_nx, out, err, errlen);
    if (r == FC_OK) { /* the whole scan: every head row, in order */
        (*out)->head_first = (*out)->pushed = 0;
        (*out)->head_end = g->nx;
    }
    return r;
}

static fc_result open_tile(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance, int32_t row_begin,
                           int32_t row_end, int32_t col_begin, int32_t col_end, int all_columns, fc_recon_stream **out,
                           char *err, size_t errlen);

fc_result fc_recon_stream_open_rows(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance,
                                    int32_t row_begin, int32_t row_end, fc_recon_stream **out, char *err, size_t errlen)
{
    if (!p) {
        return FC_ERR_NULL_ARGUMENT;
    }
    return open_tile(g, p, with_variance, row_begin, row_end, 0, p->out_ny, 1, out, err, errlen);
}

fc_result fc_recon_stream_open_tile(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance,
                                    int32_t row_begin, int32_t row_end, int32_t col_begin, int32_t col_end,
                                    fc_recon_stream **out, char *err, size_t errlen)
{
    return open_tile(g, p, with_variance, row_begin, row_end, col_begin, col_end, 0, out, err, errlen);
}

/* all_columns: the pushed rows hold every head column (fc_recon_stream_open_rows), not only those the tile needs. */
static fc_result open_tile(const fc_scan_geometry *g, const fc_recon_params *p, int with_variance, int32_t row_begin,
                           int32_t row_end, int32_t col_begin, int32_t col_end, int all_columns, fc_recon_stream **out,
                           char *err, size_t errlen)
{
    if (!g || !p || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    fc_result r = recon_check_params(g, p);
    if (r != FC_OK) {
        set_error(err, errlen, "reconstruction stream: invalid geometry or parameters");
        return r;
    }
    if (row_begin < 0 || row_end <= row_begin || row_end > p->out_nx) {
        set_error(err, errlen, "reconstruction stream: output rows [%d, %d) are not within [0, %d)", (int)row_begin,
                  (int)row_end, (int)p->out_nx);
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (col_begin < 0 || col_end <= col_begin || col_end > p->out_ny) {
        set_error(err, errlen, "reconstruction stream: output columns [%d, %d) are not within [0, %d)", (int)col_begin,
                  (int)col_end, (int)p->out_ny);
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (with_variance && p->sensor_basis != FC_BASIS_BOX) {
        set_error(err, errlen, "reconstruction stream: variance needs the box sensor basis");
        return FC_ERR_UNSUPPORTED;
    }
    fc_recon_stream *s = calloc(1, sizeof *s);
    if (!s) {
        return FC_ERR_NO_MEMORY;
    }
    s->g = *g;
    s->p = *p;
    s->with_var = with_variance != 0;
    s->next = row_begin;
    s->row_end = row_end;
    s->col_begin = col_begin;
    s->col_end = col_end;
    s->x.g = &s->g;
    s->x.p = &s->p;
    r = recon_ctx_init(&s->x, &s->g, &s->p);
    s->first = malloc(sizeof(int32_t) * (size_t)p->out_nx);
    s->last = malloc(sizeof(int32_t) * (size_t)p->out_nx);
    if (r == FC_OK && (!s->first || !s->last)) {
        r = FC_ERR_NO_MEMORY;
    }
    if (r == FC_OK) {
        s->ring = plan_ranges(s);
        s->batch = 1;
        plan_columns(s);
        if (all_columns) {
            s->n_first = 0;
            s->n_end = g->ny;
        }
        s->rows = calloc((size_t)s->ring, sizeof *s->rows);
        s->vrows = s->with_var ? calloc((size_t)s->ring, sizeof *s->vrows) : NULL;
        if (!s->rows || (s->with_var && !s->vrows)) {
            r = FC_ERR_NO_MEMORY;
        }
        s->x.ring = s->ring;
        s->x.rows = s->rows;
        s->x.vrows = s->vrows;
        s->x.n_first = s->n_first;
        s->x.q_begin = col_begin;
        s->x.q_end = col_end;
        s->x.inline_g = p->mode == FC_RECON_APPROX && p->sensor_basis == FC_BASIS_BOX;
        s->x.cbuf = NULL;
    }
    if (r != FC_OK) {
        set_error(err, errlen, "reconstruction stream: %s",
                  r == FC_ERR_NO_MEMORY ? "out of memory" : "basis support too wide for the kernel");
        fc_recon_stream_close(s);
        return r;
    }
    *out = s;
    return FC_OK;
}

static int view3_ok(const int64_t shape[3], const int64_t stride[3], const int64_t want[3], int writable)
{
    for (int k = 0; k < 3; ++k) {
        if (shape[k] != want[k]) {
            return 0;
        }
        if (writable && stride[k] == 0 && shape[k] > 1) {
            return 0;
        }
    }
    return 1;
}

/* Copy a head row (any strides) into ring slot dst, [n][row][col] contiguous. */
static void copy_row(const fc_view3f *v, float *dst)
{
    const int64_t ny = v->shape[0], h = v->shape[1], w = v->shape[2];
    for (int64_t n = 0; n < ny; ++n) {
        for (int64_t r = 0; r < h; ++r) {
            const float *src = v->data + n * v->stride[0] + r * v->stride[1];
            float *d = dst + (n * h + r) * w;
            if (v->stride[2] == 1) {
                memcpy(d, src, sizeof(float) * (size_t)w);
            } else {
                for (int64_t c = 0; c < w; ++c) {
                    d[c] = src[c * v->stride[2]];
                }
            }
        }
    }
}

/* The ring's own slots (both arrays at once), allocated at the first push that copies. */
static fc_result ensure_slots(fc_recon_stream *s, size_t slot)
{
    if (!s->slots) {
        s->slots = malloc(sizeof(float) * slot * (size_t)s->ring);
    }
    if (s->with_var && !s->vslots) {
        s->vslots = malloc(sizeof(float) * slot * (size_t)s->ring);
    }
    if (!s->slots || (s->with_var && !s->vslots)) {
        set_error(s->err, sizeof s->err, "out of memory for the ring of %d head rows", (int)s->ring);
        return FC_ERR_NO_MEMORY;
    }
    return FC_OK;
}

/* Push head row `pushed`: copied into its ring slot (copy = 1 or a non-box sensor basis, which deconvolves into
 * it) or read in place from the caller's views later. */
static fc_result push_row(fc_recon_stream *s, const fc_view3f *e, const fc_view3f *var, int copy)
{
    if (!s || !e || !e->data) {
        return FC_ERR_NULL_ARGUMENT;
    }
    s->err[0] = 0;
    const int64_t want[3] = {s->n_end - s->n_first, s->g.height, s->g.width};
    if (s->pushed >= s->head_end) {
        set_error(s->err, sizeof s->err, "all %d head rows were already pushed", (int)s->npushed);
        return FC_ERR_STATE;
    }
    if (!view3_ok(e->shape, e->stride, want, 0) ||
        (var && (!var->data || !view3_ok(var->shape, var->stride, want, 0)))) {
        set_error(s->err, sizeof s->err, "a head row must have shape (%d, %d, %d)", (int)want[0], (int)want[1],
                  (int)want[2]);
        return FC_ERR_INVALID_ARGUMENT;
    }
    if ((var != NULL) != s->with_var) {
        set_error(s->err, sizeof s->err,
                  s->with_var ? "this stream needs a variance row with every head row"
                              : "this stream was opened without variance");
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int32_t m = s->pushed, evicted = m - s->ring;
    if (s->next < s->row_end && s->last[s->next] >= 0 && s->first[s->next] <= evicted) {
        set_error(s->err, sizeof s->err, "pop output row %d before pushing head row %d", (int)s->next, (int)m);
        return FC_ERR_STATE;
    }
    const size_t slot = (size_t)want[0] * (size_t)s->g.height * (size_t)s->g.width;
    const int32_t k = m % s->ring;
    const fc_view3f own = {NULL, {want[0], want[1], want[2]}, {(int64_t)s->g.height * s->g.width, s->g.width, 1}};
    copy = copy || s->p.sensor_basis != FC_BASIS_BOX;
    fc_result r = copy ? ensure_slots(s, slot) : FC_OK;
    if (r != FC_OK) {
        return r;
    }
    if (!copy) {
        s->rows[k] = *e;
    } else if (s->p.sensor_basis == FC_BASIS_BOX) {
        s->rows[k] = own;
        s->rows[k].data = s->slots + (size_t)k * slot;
        copy_row(e, s->slots + (size_t)k * slot);
    } else { /* deconvolve each head of the row into its slot, as fc_reconstruct() does into its buffer */
        s->rows[k] = own;
        s->rows[k].data = s->slots + (size_t)k * slot;
        s->x.e = e->data;
        const int64_t es[4] = {0, e->stride[0], e->stride[1], e->stride[2]};
        memcpy(s->x.es, es, sizeof es);
        s->x.cbuf = s->slots + (size_t)k * slot;
        (void)parallel_for(s->p.threads, want[0], recon_deconvolve_head, &s->x);
        s->x.cbuf = NULL;
    }
    if (var && copy) {
        s->vrows[k] = own;
        s->vrows[k].data = s->vslots + (size_t)k * slot;
        copy_row(var, s->vslots + (size_t)k * slot);
    } else if (var) {
        s->vrows[k] = *var;
    }
    s->pushed = m + 1;
    s->npushed++;
    return FC_OK;
}

fc_result fc_recon_stream_push(fc_recon_stream *s, const fc_view3f *e, const fc_view3f *var)
{
    return push_row(s, e, var, 1);
}

fc_result fc_recon_stream_push_borrowed(fc_recon_stream *s, const fc_view3f *e, const fc_view3f *var)
{
    return push_row(s, e, var, 0);
}

fc_result fc_recon_stream_pop(fc_recon_stream *s, fc_view3f_mut *out, fc_view3f_mut *out_var, int32_t *row)
{
    if (!s || !out || !out->data || !row) {
        return FC_ERR_NULL_ARGUMENT;
    }
    s->err[0] = 0;
    *row = -1;
    const int64_t want[3] = {s->col_end - s->col_begin, s->g.height, s->g.width};
    if (!view3_ok(out->shape, out->stride, want, 1) ||
        (out_var && (!out_var->data || !view3_ok(out_var->shape, out_var->stride, want, 1)))) {
        set_error(s->err, sizeof s->err, "an output row must have shape (%d, %d, %d)", (int)want[0], (int)want[1],
                  (int)want[2]);
        return FC_ERR_INVALID_ARGUMENT;
    }
    if ((out_var != NULL) != s->with_var) {
        set_error(s->err, sizeof s->err,
                  s->with_var ? "this stream produces a variance row: pass out_var"
                              : "this stream was opened without variance");
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int32_t P = s->next;
    if (P >= s->row_end || s->last[P] >= s->pushed) {
        return FC_OK;
    }
    /* the kernel addresses out[P − p_begin][Q − col_begin][row]: row P at the caller's buffer */
    s->out4 = (fc_view4f_mut){
        out->data, {s->p.out_nx, want[0], want[1], want[2]}, {0, out->stride[0], out->stride[1], out->stride[2]}};
    s->x.out = &s->out4;
    s->x.out_var = NULL;
    if (out_var) {
        s->outv4 = (fc_view4f_mut){out_var->data,
                                   {s->p.out_nx, want[0], want[1], want[2]},
                                   {0, out_var->stride[0], out_var->stride[1], out_var->stride[2]}};
        s->x.out_var = &s->outv4;
    }
    s->x.p_begin = P;
    s->x.p_end = P + 1;
    (void)parallel_for(s->p.threads, recon_row_blocks(&s->x), recon_row, &s->x);
    s->next = P + 1;
    *row = P;
    return FC_OK;
}

fc_result fc_recon_stream_set_batch(fc_recon_stream *s, int32_t rows)
{
    if (!s) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (s->npushed > 0) {
        set_error(s->err, sizeof s->err, "the batch is set before the first push");
        return FC_ERR_STATE;
    }
    if (rows < 1 || rows > s->row_end - s->next) {
        set_error(s->err, sizeof s->err, "a batch of %d output rows is not within [1, %d]", (int)rows,
                  (int)(s->row_end - s->next));
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int32_t ring = ring_for(s, rows);
    fc_view3f *r = calloc((size_t)ring, sizeof *r), *v = s->with_var ? calloc((size_t)ring, sizeof *v) : NULL;
    if (!r || (s->with_var && !v)) {
        free(r);
        free(v);
        set_error(s->err, sizeof s->err, "out of memory");
        return FC_ERR_NO_MEMORY;
    }
    free(s->rows);
    free(s->vrows);
    s->x.rows = s->rows = r;
    s->x.vrows = s->vrows = v;
    s->x.ring = s->ring = ring;
    s->batch = rows;
    return FC_OK;
}

static int view4_ok(const fc_view4f_mut *v, const int64_t want[4])
{
    if (!v->data) {
        return 0;
    }
    for (int k = 0; k < 4; ++k) {
        if (v->shape[k] != want[k] || (v->stride[k] == 0 && want[k] > 1)) {
            return 0;
        }
    }
    return 1;
}

fc_result fc_recon_stream_pop_block(fc_recon_stream *s, fc_view4f_mut *out, fc_view4f_mut *out_var, int32_t *first,
                                    int32_t *count)
{
    if (!s || !out || !first || !count) {
        return FC_ERR_NULL_ARGUMENT;
    }
    s->err[0] = 0;
    *first = s->next;
    *count = 0;
    const int64_t want[4] = {s->batch, s->col_end - s->col_begin, s->g.height, s->g.width};
    if (!view4_ok(out, want) || (out_var && !view4_ok(out_var, want))) {
        set_error(s->err, sizeof s->err, "an output block must have shape (%d, %d, %d, %d)", (int)want[0], (int)want[1],
                  (int)want[2], (int)want[3]);
        return FC_ERR_INVALID_ARGUMENT;
    }
    if ((out_var != NULL) != s->with_var) {
        set_error(s->err, sizeof s->err,
                  s->with_var ? "this stream produces variance: pass out_var"
                              : "this stream was opened without variance");
        return FC_ERR_INVALID_ARGUMENT;
    }
    const int32_t P = s->next, n = s->row_end - P < s->batch ? s->row_end - P : s->batch;
    if (n <= 0 || last_of(s, P, n) >= s->pushed) {
        return FC_OK;
    }
    s->x.out = out; /* the kernel writes output row P + k into out[k] */
    s->x.out_var = out_var;
    s->x.p_begin = P;
    s->x.p_end = P + n;
    (void)parallel_for(s->p.threads, recon_row_blocks(&s->x), recon_row, &s->x);
    s->next = P + n;
    *count = n;
    return FC_OK;
}
