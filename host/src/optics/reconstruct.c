/* Light-field reconstruction over a whole scan (exact Eq. 7 / approximate Eq. 11–12) with variance propagation.
 * Parallel over sensor rows j (all P, Q of a row in one task); every output element is computed by one thread in a fixed order, so the
 * result is bit-identical for any thread count. Algorithm: docs/bases.md §5.
 * SPDX-License-Identifier: MIT */
#include "filtercam/reconstruct.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "common/cpu_features.h"
#include "optics/parallel.h"
#include "optics/recon_kernel.h"

#define RECON_MAX_THREADS 256
#define RECON_MAX_EXTENT  ((int64_t)1 << 31)
#define RECON_MAX_SHEAR   64 /* sensor heights: the largest row shift of an output position kept (recon_row) */

fc_result fc_recon_default_params(const fc_scan_geometry *g, fc_recon_params *p)
{
    if (!p) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_geometry_validate(g);
    if (r != FC_OK) {
        return r;
    }
    memset(p, 0, sizeof *p);
    p->mode = FC_RECON_EXACT;
    p->basis = FC_BASIS_HAT;
    (void)fc_dual_default_spec(FC_BASIS_HAT, &p->dual);
    p->sensor_basis = FC_BASIS_BOX;
    p->threads = 1;
    p->edge = FC_EDGE_NAN;
    p->out_x0 = g->x0;
    p->out_y0 = g->y0;
    p->out_step_x = p->out_step_y = g->h;
    p->out_nx = g->nx;
    p->out_ny = g->ny;
    return FC_OK;
}

fc_result recon_check_params(const fc_scan_geometry *g, const fc_recon_params *p)
{
    if (!p) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = fc_geometry_validate(g);
    if (r != FC_OK) {
        return r;
    }
    if (p->mode != FC_RECON_EXACT && p->mode != FC_RECON_APPROX) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if ((int)p->basis < 0 || p->basis >= FC_BASIS_COUNT_) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if ((int)p->sensor_basis < 0 || p->sensor_basis >= FC_BASIS_COUNT_) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (p->edge != FC_EDGE_NAN && p->edge != FC_EDGE_ZERO) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (p->threads < 1 || p->threads > RECON_MAX_THREADS) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (p->out_nx < 1 || p->out_ny < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!isfinite(p->out_x0) || !isfinite(p->out_y0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!(p->out_step_x > 0.0) || !(p->out_step_y > 0.0) || !isfinite(p->out_step_x) || !isfinite(p->out_step_y)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return FC_OK;
}

fc_result fc_recon_meta(const fc_scan_geometry *g, const fc_recon_params *p, fc_lightfield_meta *meta)
{
    if (!meta) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = recon_check_params(g, p);
    if (r != FC_OK) {
        return r;
    }
    memset(meta, 0, sizeof *meta);
    meta->pos_x0 = p->out_x0;
    meta->pos_y0 = p->out_y0;
    meta->pos_step_x = p->out_step_x;
    meta->pos_step_y = p->out_step_y;
    meta->pos_nx = p->out_nx;
    meta->pos_ny = p->out_ny;
    meta->dir_a0 = (0.5 - 0.5 * (double)g->width) * g->pitch_x / g->d;
    meta->dir_b0 = (0.5 - 0.5 * (double)g->height) * g->pitch_y / g->d;
    meta->dir_step_a = g->pitch_x / g->d;
    meta->dir_step_b = g->pitch_y / g->d;
    meta->dir_na = g->width;
    meta->dir_nb = g->height;
    meta->d = g->d;
    meta->mode = p->mode;
    meta->basis = p->basis;
    meta->sensor_basis = p->sensor_basis;
    return FC_OK;
}

/* Shape must equal `want`, strides bounded; an output (`writable`) must not repeat elements (zero stride along an
 * axis longer than 1 would make threads write the same element). */
static fc_result check_view(const float *data, const int64_t *shape, const int64_t *stride, const int64_t *want,
                            int writable)
{
    if (!data) {
        return FC_ERR_NULL_ARGUMENT;
    }
    for (int k = 0; k < 4; ++k) {
        if (shape[k] != want[k]) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (stride[k] > RECON_MAX_EXTENT || stride[k] < -RECON_MAX_EXTENT) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (writable && stride[k] == 0 && shape[k] > 1) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    return FC_OK;
}

/* NaN into o[a, b) (unit stride). The cache lines it covers whole get streaming (non-temporal) stores on x86-64:
 * nothing reads them again, and a plain store first reads every line it fills — at the rim of a B-spline scan most
 * output rows are NaN (docs/bases.md §5, "Memory access"); the partial lines at its ends, which the sum's plain
 * stores may share, get plain stores. The same NaN either way. */
static void nan_span(float *o, int64_t a, int64_t b)
{
    int64_t j = a;
#if defined(__x86_64__)
    for (; j < b && ((uintptr_t)(o + j) & 63u) != 0; ++j) {
        o[j] = NAN;
    }
    const __m128 nan4 = _mm_set1_ps(NAN);
    for (; j + 16 <= b; j += 16) {
        for (int k = 0; k < 16; k += 4) {
            _mm_stream_ps(o + j + k, nan4);
        }
    }
#endif
    for (; j < b; ++j) {
        o[j] = NAN;
    }
}

/* Order the streaming stores of nan_span() before the block's end is signalled to other threads. */
static void nan_rows_done(void)
{
#if defined(__x86_64__)
    _mm_sfence();
#endif
}

/* NaN into elements [0, jlo) and [jhi, w) of an output row (samples that need unmeasured data). */
static void fill_nan(float *o, int64_t stride, int32_t jlo, int32_t jhi, int32_t w)
{
    const int32_t j1 = jhi > jlo ? jhi : jlo;
    if (stride == 1) {
        nan_span(o, 0, jlo);
        nan_span(o, j1, w);
        return;
    }
    for (int32_t j = 0; j < jlo; ++j) {
        o[j * stride] = NAN;
    }
    for (int32_t j = j1; j < w; ++j) {
        o[j * stride] = NAN;
    }
}

/* 1/G0 = d²·(1 + a_i² + b_r²)² along sensor row r. */
static const float *ginv_row(const recon_ctx *x, int32_t r)
{
    return x->ginv + (size_t)r * (size_t)x->g->width;
}

/* The source rows of output row (pp, q, row) into src, in plan order (x terms, y terms, y taps, x taps); returns
 * their number, *jlo and *jhi the elements they all cover (empty when the row is NaN), *on_sensor 0 if a tap fell
 * off the sensor's rows. */
static int32_t row_sources(const recon_ctx *x, int32_t pp, int32_t q, int32_t row, recon_src *src, int32_t *jlo_out,
                           int32_t *jhi_out, int *on_sensor)
{
    const int32_t W = x->g->width, H = x->g->height;
    int32_t n = 0;
    const int nan_edge = x->p->edge == FC_EDGE_NAN;
    int all_bad = nan_edge && (x->ax.missing[pp] || x->ay.missing[q]);
    int32_t jlo = 0, jhi = W;
    *on_sensor = 1;
    for (int32_t tx = 0; tx < x->ax.nterms[pp] && !all_bad; ++tx) {
        const recon_term *mx = &x->ax.terms[(size_t)pp * RECON_MAX_TERMS + (size_t)tx];
        for (int32_t ty = 0; ty < x->ay.nterms[q] && !all_bad; ++ty) {
            const recon_term *my = &x->ay.terms[(size_t)q * RECON_MAX_TERMS + (size_t)ty];
            for (int32_t iy = 0; iy < my->ntaps; ++iy) {
                const int32_t r = row + my->tap_off[iy];
                if (r < 0 || r >= H) {
                    *on_sensor = 0;
                    if (nan_edge) {
                        all_bad = 1;
                        break;
                    }
                    continue;
                }
                const float *crow, *vrow = NULL;
                int64_t cstride, vstride = 1, cdown, vdown = 0;
                if (x->ring) { /* streaming: the head row's own view (ring slot or the caller's borrowed row) */
                    const fc_view3f *cv = &x->rows[mx->head % x->ring];
                    crow = cv->data + (my->head - x->n_first) * cv->stride[0] + r * cv->stride[1];
                    cstride = cv->stride[2];
                    cdown = cv->stride[1];
                    if (x->vrows) {
                        const fc_view3f *vv = &x->vrows[mx->head % x->ring];
                        vrow = vv->data + (my->head - x->n_first) * vv->stride[0] + r * vv->stride[1];
                        vstride = vv->stride[2];
                        vdown = vv->stride[1];
                    }
                } else {
                    crow = x->c + mx->head * x->cs[0] + my->head * x->cs[1] + r * x->cs[2];
                    cstride = x->cs[3];
                    cdown = x->cs[2];
                    if (x->v) {
                        vrow = x->v + mx->head * x->vs[0] + my->head * x->vs[1] + r * x->vs[2];
                        vstride = x->vs[3];
                        vdown = x->vs[2];
                    }
                }
                for (int32_t ix = 0; ix < mx->ntaps; ++ix) {
                    const int32_t off = mx->tap_off[ix];
                    const int32_t lo = off < 0 ? -off : 0, hi = off > 0 ? W - off : W;
                    if (nan_edge) {
                        jlo = lo > jlo ? lo : jlo;
                        jhi = hi < jhi ? hi : jhi;
                    }
                    const double k = mx->w * my->w * my->tap_w[iy] * mx->tap_w[ix];
                    src[n++] = (recon_src){.c = crow + off * cstride,
                                           .v = vrow ? vrow + off * vstride : NULL,
                                           .g = x->inline_g ? ginv_row(x, r) + off : NULL,
                                           .cstride = cstride,
                                           .vstride = vstride,
                                           .cdown = cdown,
                                           .vdown = vdown,
                                           .w = (float)k,
                                           .ww = (float)(k * k),
                                           .lo = lo,
                                           .hi = hi};
                }
            }
        }
    }
    if (all_bad || jlo > jhi) {
        jlo = jhi = 0;
    }
    *jlo_out = jlo;
    *jhi_out = jhi;
    return n;
}

/* Output row (pp, q, row) from its n sources: NaN outside [jlo, jhi), the sum inside. */
static void row_sum(const recon_ctx *x, int32_t pp, int32_t q, int32_t row, const recon_src *src, int32_t n,
                    int32_t jlo, int32_t jhi)
{
    const int exact = x->p->mode == FC_RECON_EXACT;
    const int64_t po = pp - x->p_begin, qo = q - x->q_begin;
    float *o = x->out->data + po * x->out->stride[0] + qo * x->out->stride[1] + row * x->out->stride[2];
    float *ov = x->out_var ? x->out_var->data + po * x->out_var->stride[0] + qo * x->out_var->stride[1] +
                                 row * x->out_var->stride[2]
                           : NULL;
    const recon_dst dst = {.o = o,
                           .ov = ov,
                           .os = x->out->stride[3],
                           .ovs = ov ? x->out_var->stride[3] : 1,
                           .f = exact ? ginv_row(x, row) : NULL};
    fill_nan(o, dst.os, jlo, jhi, x->g->width);
    if (ov) {
        fill_nan(ov, dst.ovs, jlo, jhi, x->g->width);
    }
    x->sum(src, n, jlo, jhi, &dst);
}

/* Rows [ra, rb) of output image (pp, q) of o all NaN (the position needs a head off the scan): one span when the
 * rows are contiguous. */
static void nan_rows(const recon_ctx *x, const fc_view4f_mut *o, int32_t pp, int32_t q, int32_t ra, int32_t rb)
{
    const int32_t W = x->g->width;
    float *row = o->data + (pp - x->p_begin) * o->stride[0] + (q - x->q_begin) * o->stride[1] + ra * o->stride[2];
    if (o->stride[3] == 1 && o->stride[2] == W) {
        nan_span(row, 0, (int64_t)(rb - ra) * W);
        return;
    }
    for (int32_t r = ra; r < rb; ++r) {
        fill_nan(row + (r - ra) * o->stride[2], o->stride[3], 0, 0, W);
    }
}

/* Output rows [ra, rb) of position (pp, q). While every tap stays on the sensor the sources of one row are those of
 * the row above moved down one sensor row (the same pointers row_sources() would give), so they are planned once
 * per run. */
static void recon_run(const recon_ctx *x, int32_t pp, int32_t q, int32_t ra, int32_t rb, int32_t worker)
{
    if (x->p->edge == FC_EDGE_NAN && (x->ax.missing[pp] || x->ay.missing[q])) {
        nan_rows(x, x->out, pp, q, ra, rb);
        if (x->out_var) {
            nan_rows(x, x->out_var, pp, q, ra, rb);
        }
        return;
    }
    recon_src *src = x->srcs + (size_t)worker * (size_t)x->max_srcs;
    int32_t jlo, jhi, tap_max = 0;
    int on_sensor;
    int32_t n = row_sources(x, pp, q, ra, src, &jlo, &jhi, &on_sensor);
    for (int32_t ty = 0; ty < x->ay.nterms[q]; ++ty) {
        const recon_term *my = &x->ay.terms[(size_t)q * RECON_MAX_TERMS + (size_t)ty];
        for (int32_t iy = 0; iy < my->ntaps; ++iy) {
            tap_max = my->tap_off[iy] > tap_max ? my->tap_off[iy] : tap_max;
        }
    }
    if (!on_sensor || rb - 1 + tap_max >= x->g->height) { /* a tap leaves the sensor within the run: row by row */
        for (int32_t row = ra; row < rb; ++row) {
            n = row_sources(x, pp, q, row, src, &jlo, &jhi, &on_sensor);
            row_sum(x, pp, q, row, src, n, jlo, jhi);
        }
        return;
    }
    for (int32_t row = ra; row < rb; ++row) {
        row_sum(x, pp, q, row, src, n, jlo, jhi);
        for (int32_t k = 0; k < n; ++k) {
            src[k].c += src[k].cdown;
            src[k].v = src[k].v ? src[k].v + src[k].vdown : NULL;
            src[k].g = src[k].g ? src[k].g + x->g->width : NULL;
        }
    }
}

/* Values of t per item of the parallel loop over rows. Each head image and output image is visited in runs of
 * this many consecutive rows: memory streams well only in long runs (docs/bases.md §5). Where positions share head
 * columns (x_heads > 1: the B-splines), the runs of a block must stay cached while the positions that share a head
 * row pass: the rows of x_heads + 1 head columns, at most RECON_SHARED_BLOCK_BYTES, one core's L2 (blocks of up
 * to 8 MiB, for the L3, took 5–12 % longer). Where none is shared (one head along x: an interpolating basis at the
 * nodes) nothing is read twice and the longest runs win: RECON_BLOCK_BYTES (1 MiB cost 1–22 %). */
#define RECON_BLOCK_BYTES        ((int64_t)8 << 20)
#define RECON_SHARED_BLOCK_BYTES ((int64_t)1 << 20)
static int32_t rows_per_item(const recon_ctx *x)
{
    const int64_t per_t = (int64_t)(x->x_heads + 1) * x->g->ny * x->g->width * (int64_t)sizeof(float) * (x->v ? 2 : 1);
    const int64_t r = (x->x_heads > 1 ? RECON_SHARED_BLOCK_BYTES : RECON_BLOCK_BYTES) / per_t;
    return r < 2 ? 2 : r > 32 ? 32 : (int32_t)r;
}

int64_t recon_row_blocks(const recon_ctx *x)
{
    const int32_t R = rows_per_item(x);
    return (x->t_count + R - 1) / R;
}

void recon_row(void *ctx, int64_t index, int32_t worker)
{
    const recon_ctx *x = ctx;
    const int32_t R = rows_per_item(x), t0 = x->t_first + (int32_t)index * R, H = x->g->height;
    /* Output row `row` of position Q is visited at t = row − shift[Q]: at one t every position reads the same
     * sensor rows of each head (docs/bases.md §5), so a block of t reads each head row it needs once, for all the
     * positions that share it, from cache. */
    for (int32_t pp = x->p_begin; pp < x->p_end; ++pp) {
        for (int32_t q = x->q_begin; q < x->q_end; ++q) {
            const int32_t ra = t0 + x->row_shift[q], rb = ra + R;
            if (rb > 0 && ra < H) {
                recon_run(x, pp, q, ra > 0 ? ra : 0, rb < H ? rb : H, worker);
            }
        }
    }
    nan_rows_done();
}

/* Non-box sensor basis: coefficients of head `index` by separable deconvolution, then (approximate mode) the
 * division by G0 at the coefficient nodes (Eq. 10: the geometric term is constant per sensor basis function). */
void recon_deconvolve_head(void *ctx, int64_t index, int32_t worker)
{
    const recon_ctx *x = ctx;
    const int32_t W = x->g->width, H = x->g->height, n = (int32_t)(index % x->g->ny), m = (int32_t)(index / x->g->ny);
    double *buf = x->scratch + (size_t)worker * (size_t)(W > H ? W : H);
    float *img = x->cbuf + (size_t)index * (size_t)W * (size_t)H;
    const float *src = x->e + m * x->es[0] + n * x->es[1];
    for (int32_t r = 0; r < H; ++r) {
        for (int32_t j = 0; j < W; ++j) {
            buf[j] = (double)src[r * x->es[2] + j * x->es[3]];
        }
        recon_band_solve(&x->bx, buf);
        for (int32_t j = 0; j < W; ++j) {
            img[(size_t)r * (size_t)W + (size_t)j] = (float)buf[j];
        }
    }
    const double d2 = x->g->d * x->g->d;
    for (int32_t j = 0; j < W; ++j) {
        for (int32_t r = 0; r < H; ++r) {
            buf[r] = (double)img[(size_t)r * (size_t)W + (size_t)j];
        }
        recon_band_solve(&x->by, buf);
        for (int32_t r = 0; r < H; ++r) {
            double v = buf[r];
            if (x->p->mode == FC_RECON_APPROX) {
                const double qq = 1.0 + x->a2[j] + x->b2[r];
                v *= d2 * qq * qq;
            }
            img[(size_t)r * (size_t)W + (size_t)j] = (float)v;
        }
    }
}

void recon_ctx_free(recon_ctx *x)
{
    recon_axis_free(&x->ax);
    recon_axis_free(&x->ay);
    recon_band_free(&x->bx);
    recon_band_free(&x->by);
    free(x->a2);
    free(x->b2);
    free(x->scratch);
    free(x->srcs);
    free(x->ginv);
    free(x->row_shift);
    free(x->cbuf);
}

/* Source rows one output row can have along an axis: the most taps over all its positions' terms. */
static int32_t axis_max_sources(const recon_axis *ax)
{
    int32_t most = 0;
    for (int32_t P = 0; P < ax->npos; ++P) {
        int32_t n = 0;
        for (int32_t t = 0; t < ax->nterms[P]; ++t) {
            n += ax->terms[(size_t)P * RECON_MAX_TERMS + (size_t)t].ntaps;
        }
        most = n > most ? n : most;
    }
    return most;
}

fc_result recon_ctx_init(recon_ctx *x, const fc_scan_geometry *g, const fc_recon_params *p)
{
    fc_filter1d phi, sensor;
    fc_result r = fc_basis_filter(p->basis, &phi);
    if (r == FC_OK) {
        r = fc_basis_filter(p->sensor_basis, &sensor);
    }
    if (r != FC_OK) {
        return r;
    }
    const int drop = p->edge == FC_EDGE_ZERO;
    int rc = recon_axis_build(&x->ax, p->out_nx, p->out_x0, p->out_step_x, g->x0, g->h, g->nx, g->pitch_x, &phi,
                              &sensor, drop);
    if (rc == 0) {
        rc = recon_axis_build(&x->ay, p->out_ny, p->out_y0, p->out_step_y, g->y0, g->h, g->ny, g->pitch_y, &phi,
                              &sensor, drop);
    }
    if (rc == -2) {
        return FC_ERR_UNSUPPORTED;
    }
    if (rc != 0) {
        return FC_ERR_NO_MEMORY;
    }
    const int32_t W = g->width, H = g->height, nmax = W > H ? W : H;
    x->a2 = malloc(sizeof(double) * (size_t)W);
    x->b2 = malloc(sizeof(double) * (size_t)H);
    x->scratch = malloc(sizeof(double) * (size_t)nmax * (size_t)p->threads);
    x->max_srcs = axis_max_sources(&x->ax) * axis_max_sources(&x->ay);
    x->srcs = malloc(sizeof(recon_src) * (size_t)(x->max_srcs > 0 ? x->max_srcs : 1) * (size_t)p->threads);
    x->ginv = malloc(sizeof(float) * (size_t)W * (size_t)H);
    if (!x->a2 || !x->b2 || !x->scratch || !x->srcs || !x->ginv) {
        return FC_ERR_NO_MEMORY;
    }
    for (int32_t i = 0; i < W; ++i) {
        const double a = (i + 0.5 - 0.5 * W) * g->pitch_x / g->d;
        x->a2[i] = a * a;
    }
    for (int32_t j = 0; j < H; ++j) {
        const double b = (j + 0.5 - 0.5 * H) * g->pitch_y / g->d;
        x->b2[j] = b * b;
    }
    const double d2 = g->d * g->d;
    for (int32_t j = 0; j < H; ++j) {
        for (int32_t i = 0; i < W; ++i) {
            const double q = 1.0 + x->a2[i] + x->b2[j];
            x->ginv[(size_t)j * (size_t)W + (size_t)i] = (float)(d2 * q * q);
        }
    }
    /* Output position Q reads head n's sensor rows near row + (y_Q − y_n)/pitch: visited sheared by
     * −(y_Q − y_0)/pitch, all positions read the same rows of head n at the same t. */
    x->row_shift = malloc(sizeof(int32_t) * (size_t)p->out_ny);
    if (!x->row_shift) {
        return FC_ERR_NO_MEMORY;
    }
    int32_t lo = 0, hi = 0;
    for (int32_t q = 0; q < p->out_ny; ++q) {
        const double shift = -(p->out_y0 + q * p->out_step_y - g->y0) / g->pitch_y;
        /* neighbouring positions share head rows however far apart the first and the last are (a scan wider
         * than the sensor); the bound only keeps the loop over t (H + the spread of the shifts) finite for
         * positions far off the scan */
        x->row_shift[q] = fabs(shift) < RECON_MAX_SHEAR * (double)H ? (int32_t)lround(shift) : 0;
        lo = x->row_shift[q] < lo ? x->row_shift[q] : lo;
        hi = x->row_shift[q] > hi ? x->row_shift[q] : hi;
    }
    x->t_first = -hi; /* t = row − shift over all rows [0, H) of all positions */
    x->t_count = H - lo + hi;
    for (int32_t P = 0; P < x->ax.npos; ++P) {
        x->x_heads = x->ax.nterms[P] > x->x_heads ? x->ax.nterms[P] : x->x_heads;
    }
    x->sum = recon_sum_avx2 && cpu_has_avx2_fma() ? recon_sum_avx2 : recon_sum_portable;
    if (p->sensor_basis != FC_BASIS_BOX) {
        rc = recon_band_factor(&x->bx, &sensor, W);
        if (rc == 0) {
            rc = recon_band_factor(&x->by, &sensor, H);
        }
        if (rc == -2) {
            return FC_ERR_NUMERICAL;
        }
        if (rc != 0) {
            return FC_ERR_NO_MEMORY;
        }
    }
    return FC_OK;
}

fc_result fc_reconstruct(const fc_scan_geometry *g, const fc_recon_params *p, const fc_view4f *e,
                         const fc_view4f *e_var, fc_view4f_mut *out, fc_view4f_mut *out_var)
{
    return recon_whole(g, p, e, e_var, out, out_var, NULL);
}

fc_result recon_whole(const fc_scan_geometry *g, const fc_recon_params *p, const fc_view4f *e, const fc_view4f *e_var,
                      fc_view4f_mut *out, fc_view4f_mut *out_var, recon_sum_fn sum)
{
    if (!e || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = recon_check_params(g, p);
    if (r != FC_OK) {
        return r;
    }
    const int64_t in_shape[4] = {g->nx, g->ny, g->height, g->width};
    const int64_t out_shape[4] = {p->out_nx, p->out_ny, g->height, g->width};
    if ((r = check_view(e->data, e->shape, e->stride, in_shape, 0)) != FC_OK) {
        return r;
    }
    if ((r = check_view(out->data, out->shape, out->stride, out_shape, 1)) != FC_OK) {
        return r;
    }
    if (out_var && !e_var) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (e_var && (r = check_view(e_var->data, e_var->shape, e_var->stride, in_shape, 0)) != FC_OK) {
        return r;
    }
    if (out_var && (r = check_view(out_var->data, out_var->shape, out_var->stride, out_shape, 1)) != FC_OK) {
        return r;
    }
    if (out_var && p->sensor_basis != FC_BASIS_BOX) {
        return FC_ERR_UNSUPPORTED;
    }
    recon_ctx x;
    memset(&x, 0, sizeof x);
    x.g = g;
    x.p = p;
    x.out = out;
    x.out_var = out_var;
    r = recon_ctx_init(&x, g, p);
    x.sum = sum ? sum : x.sum;
    if (r == FC_OK && p->sensor_basis != FC_BASIS_BOX) {
        const size_t img = (size_t)g->width * (size_t)g->height;
        x.cbuf = malloc(sizeof(float) * img * (size_t)g->nx * (size_t)g->ny);
        if (!x.cbuf) {
            r = FC_ERR_NO_MEMORY;
        } else {
            x.e = e->data;
            memcpy(x.es, e->stride, sizeof x.es);
            (void)parallel_for(p->threads, (int64_t)g->nx * g->ny, recon_deconvolve_head, &x);
            x.c = x.cbuf;
            x.cs[0] = (int64_t)g->ny * (int64_t)img;
            x.cs[1] = (int64_t)img;
            x.cs[2] = g->width;
            x.cs[3] = 1;
        }
    } else if (r == FC_OK) {
        x.c = e->data;
        memcpy(x.cs, e->stride, sizeof x.cs);
        x.inline_g = p->mode == FC_RECON_APPROX;
    }
    if (r == FC_OK) {
        if (out_var) {
            x.v = e_var->data;
            memcpy(x.vs, e_var->stride, sizeof x.vs);
        }
        x.p_begin = 0;
        x.p_end = p->out_nx;
        x.q_begin = 0;
        x.q_end = p->out_ny;
        (void)parallel_for(p->threads, recon_row_blocks(&x), recon_row, &x);
    }
    recon_ctx_free(&x);
    return r;
}
