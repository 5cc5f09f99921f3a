/* Streaming reconstruction (reconstruct_stream.h) against the whole-array fc_reconstruct(): bit-identical rows for
 * every basis, both modes, with and without variance, box and hat sensor bases, both edge policies, a finer output
 * grid and strided input; tiles (output rows × output columns) from only the head rows and columns they need, pushed
 * with and without a copy; the ring stays within the basis support independently of nx, a tile's head columns
 * independently of ny; misuse gives clear errors.
 * SPDX-License-Identifier: MIT */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/reconstruct_stream.h"

static float urand(unsigned *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (float)((double)(*s >> 8) / 16777216.0);
}

static fc_view4f_mut view4(float *p, const int64_t shape[4])
{
    fc_view4f_mut v = {p,
                       {shape[0], shape[1], shape[2], shape[3]},
                       {shape[1] * shape[2] * shape[3], shape[2] * shape[3], shape[3], 1}};
    return v;
}

/* Stream e (nx·ny·H·W) head row by head row, popping eagerly, into `got`; compare with the whole-array call. */
static void check_case(const fc_scan_geometry *g, const fc_recon_params *p, int with_var, int transpose_cols)
{
    const int64_t img = (int64_t)g->height * g->width, in_n = (int64_t)g->nx * g->ny * img;
    const int64_t out_n = (int64_t)p->out_nx * p->out_ny * img;
    float *e = malloc(sizeof(float) * (size_t)in_n), *v = malloc(sizeof(float) * (size_t)in_n);
    float *want = malloc(sizeof(float) * (size_t)out_n), *wantv = malloc(sizeof(float) * (size_t)out_n);
    float *got = malloc(sizeof(float) * (size_t)out_n), *gotv = malloc(sizeof(float) * (size_t)out_n);
    EXPECT(e && v && want && wantv && got && gotv);
    if (!e || !v || !want || !wantv || !got || !gotv) {
        return;
    }
    unsigned seed = 12345u;
    for (int64_t k = 0; k < in_n; ++k) {
        e[k] = 1.0f + urand(&seed), v[k] = 0.01f * urand(&seed);
    }
    const int64_t in_shape[4] = {g->nx, g->ny, g->height, g->width};
    const int64_t out_shape[4] = {p->out_nx, p->out_ny, g->height, g->width};
    fc_view4f ev = {e, {in_shape[0], in_shape[1], in_shape[2], in_shape[3]}, {g->ny * img, img, g->width, 1}};
    fc_view4f vv = ev;
    vv.data = v;
    fc_view4f_mut ov = view4(want, out_shape), ovv = view4(wantv, out_shape);
    EXPECT_OK(fc_reconstruct(g, p, &ev, with_var ? &vv : NULL, &ov, with_var ? &ovv : NULL));

    fc_recon_stream *s = NULL;
    char err[160] = "";
    EXPECT_OK(fc_recon_stream_open(g, p, with_var, &s, err, sizeof err));
    if (!s) {
        return;
    }
    EXPECT(fc_recon_stream_ring(s) <= 8);
    memset(got, 0xff, sizeof(float) * (size_t)out_n);
    int32_t popped = 0;
    float *colmajor = malloc(sizeof(float) * (size_t)(g->ny * img));
    for (int32_t m = 0; m < g->nx; ++m) {
        fc_view3f row = {e + m * g->ny * img, {g->ny, g->height, g->width}, {img, g->width, 1}};
        if (transpose_cols && colmajor) { /* the same row stored column-major per image: strided input */
            for (int32_t n = 0; n < g->ny; ++n) {
                for (int32_t r = 0; r < g->height; ++r) {
                    for (int32_t c = 0; c < g->width; ++c) {
                        colmajor[n * img + c * g->height + r] = row.data[n * img + r * g->width + c];
                    }
                }
            }
            row = (fc_view3f){colmajor, {g->ny, g->height, g->width}, {img, 1, g->height}};
        }
        fc_view3f vrow = {v + m * g->ny * img, {g->ny, g->height, g->width}, {img, g->width, 1}};
        EXPECT_OK(fc_recon_stream_push(s, &row, with_var ? &vrow : NULL));
        for (;;) {
            fc_view3f_mut o = {got + popped * p->out_ny * img, {p->out_ny, g->height, g->width}, {img, g->width, 1}};
            fc_view3f_mut ovr = {gotv + popped * p->out_ny * img, {p->out_ny, g->height, g->width}, {img, g->width, 1}};
            int32_t P = -2;
            EXPECT_OK(fc_recon_stream_pop(s, &o, with_var ? &ovr : NULL, &P));
            if (P < 0) {
                break;
            }
            EXPECT_EQ(P, popped);
            ++popped;
        }
    }
    free(colmajor);
    EXPECT_EQ(popped, p->out_nx);
    /* bit-identical, NaN patterns included */
    EXPECT(memcmp(want, got, sizeof(float) * (size_t)out_n) == 0);
    if (with_var) {
        EXPECT(memcmp(wantv, gotv, sizeof(float) * (size_t)out_n) == 0);
    }
    fc_recon_stream_close(s);
    free(e), free(v), free(want), free(wantv), free(got), free(gotv);
}

static fc_scan_geometry geometry(int32_t nx)
{
    fc_scan_geometry g = {.h = 2.0,
                          .d = 12.0,
                          .x0 = -3.0,
                          .y0 = 1.0,
                          .nx = nx,
                          .ny = 5,
                          .pitch_x = 0.37,
                          .pitch_y = 0.41,
                          .width = 13,
                          .height = 9};
    return g;
}

static void test_all_cases(void)
{
    const fc_scan_geometry g = geometry(7);
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        for (int mode = 0; mode < 2; ++mode) {
            for (int sensor = 0; sensor < 2; ++sensor) {
                for (int edge = 0; edge < 2; ++edge) {
                    fc_recon_params p;
                    EXPECT_OK(fc_recon_default_params(&g, &p));
                    p.basis = (fc_basis_kind)b;
                    p.mode = (fc_recon_mode)mode;
                    p.sensor_basis = sensor ? FC_BASIS_HAT : FC_BASIS_BOX;
                    p.edge = (fc_recon_edge)edge;
                    p.threads = 1 + (b % 2);
                    if (b == FC_BASIS_BSPLINE2) { /* a finer, shifted output grid */
                        p.out_x0 = g.x0 - 0.7, p.out_step_x = 0.5, p.out_nx = 15;
                        p.out_step_y = 1.0, p.out_ny = 9;
                    }
                    check_case(&g, &p, sensor == 0, b == FC_BASIS_BELL);
                }
            }
        }
    }
}

/* Slabs of output rows (fc_recon_stream_open_rows) from only the head rows they report: the same bits as those
 * rows of the whole call. */
static void test_slabs(void)
{
    const fc_scan_geometry g = geometry(9);
    const int64_t img = (int64_t)g.height * g.width, in_n = (int64_t)g.nx * g.ny * img;
    float *e = malloc(sizeof(float) * (size_t)in_n);
    unsigned seed = 99u;
    for (int64_t k = 0; k < in_n; ++k) {
        e[k] = urand(&seed);
    }
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        fc_recon_params p;
        EXPECT_OK(fc_recon_default_params(&g, &p));
        p.basis = (fc_basis_kind)b;
        p.out_x0 = g.x0 + 0.3, p.out_step_x = 0.7 * g.h, p.out_nx = 11;
        const int64_t row_n = (int64_t)p.out_ny * img, out_n = p.out_nx * row_n;
        float *want = malloc(sizeof(float) * (size_t)out_n), *got = malloc(sizeof(float) * (size_t)out_n);
        const int64_t in_shape[4] = {g.nx, g.ny, g.height, g.width},
                      out_shape[4] = {p.out_nx, p.out_ny, g.height, g.width};
        fc_view4f ev = {e, {in_shape[0], in_shape[1], in_shape[2], in_shape[3]}, {g.ny * img, img, g.width, 1}};
        fc_view4f_mut ov = view4(want, out_shape);
        EXPECT_OK(fc_reconstruct(&g, &p, &ev, NULL, &ov, NULL));
        const int32_t cuts[4] = {0, 3, 4, 11};
        for (int k = 0; k < 3; ++k) {
            fc_recon_stream *s = NULL;
            EXPECT_OK(fc_recon_stream_open_rows(&g, &p, 0, cuts[k], cuts[k + 1], &s, NULL, 0));
            if (!s) {
                continue;
            }
            int32_t first = -1, end = -1;
            EXPECT_OK(fc_recon_stream_heads(s, &first, &end));
            EXPECT(first >= 0 && end <= g.nx && first < end);
            EXPECT(k == 0 || first > 0); /* a slab takes only the head rows it needs */
            for (int32_t m = first; m < end; ++m) {
                fc_view3f row = {e + m * g.ny * img, {g.ny, g.height, g.width}, {img, g.width, 1}};
                EXPECT_OK(fc_recon_stream_push(s, &row, NULL));
                int32_t P = 0;
                while (P >= 0) {
                    fc_view3f_mut o = {got, {p.out_ny, g.height, g.width}, {img, g.width, 1}};
                    EXPECT_OK(fc_recon_stream_pop(s, &o, NULL, &P));
                    if (P < 0) {
                        break;
                    }
                    EXPECT(P >= cuts[k] && P < cuts[k + 1]);
                    EXPECT(memcmp(got, want + P * row_n, sizeof(float) * (size_t)row_n) == 0);
                }
            }
            fc_view3f row = {e, {g.ny, g.height, g.width}, {img, g.width, 1}};
            EXPECT_EQ(fc_recon_stream_push(s, &row, NULL), FC_ERR_STATE);
            fc_recon_stream_close(s);
        }
        free(want), free(got);
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    fc_recon_stream *s = NULL;
    char err[160] = "";
    EXPECT_EQ(fc_recon_stream_open_rows(&g, &p, 0, 3, 3, &s, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "output rows") != NULL);
    free(e);
}

/* Tiles of the light field (fc_recon_stream_open_tile): each popped tile row equals L[P][c0..c1) of the whole call
 * bit for bit, with the head rows copied or borrowed in place (contiguous or strided), with variance. */
static void test_tiles(void)
{
    fc_scan_geometry g = geometry(8);
    g.ny = 10;
    const int64_t img = (int64_t)g.height * g.width, in_n = (int64_t)g.nx * g.ny * img;
    float *e = malloc(sizeof(float) * (size_t)in_n), *v = malloc(sizeof(float) * (size_t)in_n);
    float *et = malloc(sizeof(float) * (size_t)in_n); /* e with every image stored column-major */
    EXPECT(e && v && et);
    if (!e || !v || !et) {
        return;
    }
    unsigned seed = 7u;
    for (int64_t k = 0; k < in_n; ++k) {
        e[k] = 1.0f + urand(&seed), v[k] = 0.01f * urand(&seed);
    }
    for (int64_t i = 0; i < (int64_t)g.nx * g.ny; ++i) {
        for (int32_t r = 0; r < g.height; ++r) {
            for (int32_t c = 0; c < g.width; ++c) {
                et[i * img + c * g.height + r] = e[i * img + r * g.width + c];
            }
        }
    }
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        for (int mode = 0; mode < 2; ++mode) {
            fc_recon_params p;
            EXPECT_OK(fc_recon_default_params(&g, &p));
            p.basis = (fc_basis_kind)b;
            p.mode = (fc_recon_mode)mode;
            p.threads = 1 + mode;
            p.edge = (fc_recon_edge)(b % 2);
            p.out_y0 = g.y0 - 0.5, p.out_step_y = 0.6 * g.h, p.out_ny = 16;
            const int64_t out_shape[4] = {p.out_nx, p.out_ny, g.height, g.width};
            const int64_t out_n = out_shape[0] * out_shape[1] * img;
            float *want = malloc(sizeof(float) * (size_t)out_n), *wantv = malloc(sizeof(float) * (size_t)out_n);
            float *got = malloc(sizeof(float) * (size_t)(p.out_ny * img)),
                  *gotv = malloc(sizeof(float) * (size_t)(p.out_ny * img));
            fc_view4f ev = {e, {g.nx, g.ny, g.height, g.width}, {g.ny * img, img, g.width, 1}}, vv = ev;
            vv.data = v;
            fc_view4f_mut ov = view4(want, out_shape), ovv = view4(wantv, out_shape);
            EXPECT_OK(fc_reconstruct(&g, &p, &ev, &vv, &ov, &ovv));
            const int32_t rcut[3] = {0, 3, p.out_nx}, ccut[4] = {0, 5, 6, p.out_ny};
            for (int tr = 0; tr < 2; ++tr) {
                for (int tc = 0; tc < 3; ++tc) {
                    const int32_t c0 = ccut[tc], c1 = ccut[tc + 1],
                                  kind = (tr * 3 + tc) % 3; /* copy, borrow, strided */
                    fc_recon_stream *s = NULL;
                    char err[160] = "";
                    EXPECT_OK(
                        fc_recon_stream_open_tile(&g, &p, 1, rcut[tr], rcut[tr + 1], c0, c1, &s, err, sizeof err));
                    if (!s) {
                        continue;
                    }
                    int32_t first = -1, end = -1, n0 = -1, n1 = -1;
                    EXPECT_OK(fc_recon_stream_heads(s, &first, &end));
                    EXPECT_OK(fc_recon_stream_head_columns(s, &n0, &n1));
                    EXPECT(n0 >= 0 && n0 < n1 && n1 <= g.ny);
                    EXPECT(tc != 1 || n1 - n0 <= 5); /* one output column needs at most the support's heads */
                    int32_t popped = rcut[tr];
                    for (int32_t m = first; m < end; ++m) {
                        const int64_t at = (m * g.ny + n0) * img;
                        fc_view3f row = {e + at, {n1 - n0, g.height, g.width}, {img, g.width, 1}};
                        if (kind == 2) {
                            row = (fc_view3f){et + at, {n1 - n0, g.height, g.width}, {img, 1, g.height}};
                        }
                        fc_view3f vrow = {v + at, {n1 - n0, g.height, g.width}, {img, g.width, 1}};
                        EXPECT_OK(kind == 0 ? fc_recon_stream_push(s, &row, &vrow)
                                            : fc_recon_stream_push_borrowed(s, &row, &vrow));
                        for (int32_t P = 0; P >= 0;) {
                            const int64_t w = c1 - c0;
                            fc_view3f_mut o = {got, {w, g.height, g.width}, {img, g.width, 1}};
                            fc_view3f_mut ovr = {gotv, {w, g.height, g.width}, {img, g.width, 1}};
                            EXPECT_OK(fc_recon_stream_pop(s, &o, &ovr, &P));
                            if (P < 0) {
                                break;
                            }
                            EXPECT_EQ(P, popped);
                            ++popped;
                            const int64_t off = ((int64_t)P * p.out_ny + c0) * img;
                            EXPECT(memcmp(got, want + off, sizeof(float) * (size_t)(w * img)) == 0);
                            EXPECT(memcmp(gotv, wantv + off, sizeof(float) * (size_t)(w * img)) == 0);
                        }
                    }
                    EXPECT_EQ(popped, rcut[tr + 1]);
                    fc_recon_stream_close(s);
                }
            }
            free(want), free(wantv), free(got), free(gotv);
        }
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    fc_recon_stream *s = NULL;
    char err[160] = "";
    EXPECT_EQ(fc_recon_stream_open_tile(&g, &p, 0, 0, 2, 4, 11, &s, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "output columns") != NULL);
    free(e), free(v), free(et);
}

/* A tile's head columns, like the ring, depend on the basis and the tile, not on the size of the grid. */
static void test_tile_columns_independent_of_ny(void)
{
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        int32_t cols[2];
        for (int k = 0; k < 2; ++k) {
            fc_scan_geometry g = geometry(6);
            g.ny = k ? 400 : 20;
            fc_recon_params p;
            EXPECT_OK(fc_recon_default_params(&g, &p));
            p.basis = (fc_basis_kind)b;
            fc_recon_stream *s = NULL;
            EXPECT_OK(fc_recon_stream_open_tile(&g, &p, 1, 0, g.nx, 8, 12, &s, NULL, 0));
            int32_t n0 = 0, n1 = 0;
            EXPECT_OK(fc_recon_stream_head_columns(s, &n0, &n1));
            cols[k] = n1 - n0;
            fc_recon_stream_close(s);
        }
        EXPECT_EQ(cols[0], cols[1]);
        EXPECT(cols[0] >= 4 && cols[0] <= 8);
    }
}

/* Blocks of output rows (fc_recon_stream_set_batch, fc_recon_stream_pop_block): the same bits as the whole call,
 * for batches that divide the rows and that do not; the ring grows by the batch; misuse is refused. */
static void test_blocks(void)
{
    const fc_scan_geometry g = geometry(9);
    const int64_t img = (int64_t)g.height * g.width, in_n = (int64_t)g.nx * g.ny * img;
    float *e = malloc(sizeof(float) * (size_t)in_n), *v = malloc(sizeof(float) * (size_t)in_n);
    EXPECT(e && v);
    if (!e || !v) {
        return;
    }
    unsigned seed = 31u;
    for (int64_t k = 0; k < in_n; ++k) {
        e[k] = 1.0f + urand(&seed), v[k] = 0.01f * urand(&seed);
    }
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        fc_recon_params p;
        EXPECT_OK(fc_recon_default_params(&g, &p));
        p.basis = (fc_basis_kind)b;
        p.mode = (fc_recon_mode)(b % 2);
        p.threads = 2;
        p.out_x0 = g.x0 - 0.4, p.out_step_x = 0.5 * g.h, p.out_nx = 17;
        const int64_t out_shape[4] = {p.out_nx, p.out_ny, g.height, g.width}, row_n = (int64_t)p.out_ny * img;
        float *want = malloc(sizeof(float) * (size_t)(p.out_nx * row_n)),
              *wantv = malloc(sizeof(float) * (size_t)(p.out_nx * row_n));
        fc_view4f ev = {e, {g.nx, g.ny, g.height, g.width}, {g.ny * img, img, g.width, 1}}, vv = ev;
        vv.data = v;
        fc_view4f_mut ov = view4(want, out_shape), ovv = view4(wantv, out_shape);
        EXPECT_OK(fc_reconstruct(&g, &p, &ev, &vv, &ov, &ovv));
        const int32_t batches[3] = {1, 4, 5};
        for (int k = 0; k < 3; ++k) {
            const int32_t B = batches[k];
            fc_recon_stream *s = NULL;
            EXPECT_OK(fc_recon_stream_open(&g, &p, 1, &s, NULL, 0));
            if (!s) {
                continue;
            }
            const int32_t ring1 = fc_recon_stream_ring(s);
            EXPECT_OK(fc_recon_stream_set_batch(s, B));
            EXPECT(fc_recon_stream_ring(s) >= ring1 && fc_recon_stream_ring(s) <= ring1 + B);
            const int64_t block_shape[4] = {B, p.out_ny, g.height, g.width};
            float *got = malloc(sizeof(float) * (size_t)(B * row_n)),
                  *gotv = malloc(sizeof(float) * (size_t)(B * row_n));
            fc_view4f_mut o = view4(got, block_shape), ovr = view4(gotv, block_shape);
            int32_t done = 0;
            for (int32_t m = 0; m < g.nx; ++m) {
                fc_view3f row = {e + m * g.ny * img, {g.ny, g.height, g.width}, {img, g.width, 1}};
                fc_view3f vrow = {v + m * g.ny * img, {g.ny, g.height, g.width}, {img, g.width, 1}};
                EXPECT_OK(fc_recon_stream_push_borrowed(s, &row, &vrow));
                for (int32_t count = 1; count > 0;) {
                    int32_t first = -1;
                    EXPECT_OK(fc_recon_stream_pop_block(s, &o, &ovr, &first, &count));
                    if (count == 0) {
                        break;
                    }
                    EXPECT_EQ(first, done);
                    EXPECT(count == B || first + count == p.out_nx);
                    EXPECT(memcmp(got, want + first * row_n, sizeof(float) * (size_t)(count * row_n)) == 0);
                    EXPECT(memcmp(gotv, wantv + first * row_n, sizeof(float) * (size_t)(count * row_n)) == 0);
                    done += count;
                }
            }
            EXPECT_EQ(done, p.out_nx);
            EXPECT_EQ(fc_recon_stream_set_batch(s, 2), FC_ERR_STATE); /* after the first push */
            fc_recon_stream_close(s);
            free(got), free(gotv);
        }
        fc_recon_stream *s = NULL;
        EXPECT_OK(fc_recon_stream_open(&g, &p, 0, &s, NULL, 0));
        EXPECT_EQ(fc_recon_stream_set_batch(s, 0), FC_ERR_INVALID_ARGUMENT);
        EXPECT_EQ(fc_recon_stream_set_batch(s, p.out_nx + 1), FC_ERR_INVALID_ARGUMENT);
        EXPECT_OK(fc_recon_stream_set_batch(s, 3));
        fc_view4f_mut wrong = view4(want, out_shape); /* shape[0] is not the batch */
        int32_t first = 0, count = 0;
        EXPECT_EQ(fc_recon_stream_pop_block(s, &wrong, NULL, &first, &count), FC_ERR_INVALID_ARGUMENT);
        EXPECT(strstr(fc_recon_stream_error(s), "block") != NULL);
        fc_recon_stream_close(s);
        free(want), free(wantv);
    }
    free(e), free(v);
}

/* The ring is set by the basis support and output grid, not by the number of head rows. */
static void test_ring_independent_of_nx(void)
{
    for (int b = 0; b < FC_BASIS_COUNT_; ++b) {
        int32_t rings[2];
        for (int k = 0; k < 2; ++k) {
            const fc_scan_geometry g = geometry(k ? 400 : 20);
            fc_recon_params p;
            EXPECT_OK(fc_recon_default_params(&g, &p));
            p.basis = (fc_basis_kind)b;
            fc_recon_stream *s = NULL;
            EXPECT_OK(fc_recon_stream_open(&g, &p, 1, &s, NULL, 0));
            rings[k] = fc_recon_stream_ring(s);
            fc_recon_stream_close(s);
        }
        EXPECT_EQ(rings[0], rings[1]);
        EXPECT(rings[0] >= 1 && rings[0] <= 5);
    }
}

static void test_misuse(void)
{
    const fc_scan_geometry g = geometry(6);
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&g, &p));
    p.basis = FC_BASIS_BSPLINE3;
    p.edge = FC_EDGE_ZERO;
    fc_recon_stream *s = NULL;
    EXPECT_OK(fc_recon_stream_open(&g, &p, 0, &s, NULL, 0));
    const int64_t img = (int64_t)g.height * g.width;
    float *buf = calloc((size_t)(g.ny * img), sizeof(float));
    fc_view3f row = {buf, {g.ny, g.height, g.width}, {img, g.width, 1}};
    fc_view3f bad = {buf, {g.ny, g.height, g.width - 1}, {img, g.width, 1}};
    fc_view3f_mut out = {buf, {g.ny, g.height, g.width}, {img, g.width, 1}};
    EXPECT_EQ(fc_recon_stream_push(s, &bad, NULL), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(fc_recon_stream_error(s), "shape") != NULL);
    EXPECT_EQ(fc_recon_stream_push(s, &row, &row), FC_ERR_INVALID_ARGUMENT); /* no variance in this stream */
    /* pushing without popping overruns the ring */
    fc_result r = FC_OK;
    for (int32_t m = 0; m < g.nx && r == FC_OK; ++m) {
        r = fc_recon_stream_push(s, &row, NULL);
    }
    EXPECT_EQ(r, FC_ERR_STATE);
    EXPECT(strstr(fc_recon_stream_error(s), "pop output row") != NULL);
    int32_t P = -2;
    fc_view3f_mut wrong = out;
    wrong.shape[0] = 1;
    EXPECT_EQ(fc_recon_stream_pop(s, &wrong, NULL, &P), FC_ERR_INVALID_ARGUMENT);
    EXPECT_OK(fc_recon_stream_pop(s, &out, NULL, &P));
    EXPECT_EQ(P, 0);
    fc_recon_stream_close(s);
    fc_recon_params q = p;
    q.sensor_basis = FC_BASIS_HAT;
    char err[160] = "";
    EXPECT_EQ(fc_recon_stream_open(&g, &q, 1, &s, err, sizeof err), FC_ERR_UNSUPPORTED);
    EXPECT(strstr(err, "variance") != NULL);
    free(buf);
}

int main(void)
{
    test_all_cases();
    test_slabs();
    test_tiles();
    test_blocks();
    test_ring_independent_of_nx();
    test_tile_columns_independent_of_ny();
    test_misuse();
    TEST_DONE();
}
