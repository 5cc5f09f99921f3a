/* The NaN rim of a B-spline reconstruction (written with streaming stores over whole cache lines, docs/bases.md §5):
 * NaN exactly where the plan lacks data, nothing written outside the output rows, and the same bits for output rows
 * at every alignment — rows padded by 3 floats (each row starts at another offset within a cache line), at 17
 * offsets of the whole array, against a contiguous, aligned output.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "filtercam/reconstruct.h"

#define NH   4 /* heads per axis */
#define W    150
#define H    60
#define K    20 /* h / pitch: the sensor rim of the cubic B-spline at the nodes */
#define PAD  3  /* floats between padded output rows */
#define SENT 12345.0f

static const fc_scan_geometry geom = {
    .h = 0.2, .d = 5.0, .nx = NH, .ny = NH, .pitch_x = 0.01, .pitch_y = 0.01, .width = W, .height = H};

static int expect_nan(int P, int Q, int row, int col)
{
    return P == 0 || P == NH - 1 || Q == 0 || Q == NH - 1 || row < K || row >= H - K || col < K || col >= W - K;
}

static void run(fc_recon_mode mode, int with_var)
{
    const size_t img = (size_t)H * W, n = (size_t)NH * NH * img;
    const size_t prow = W + PAD, pimg = (size_t)H * prow, pn = (size_t)NH * NH * pimg, guard = 32;
    float *e = malloc(sizeof(float) * n), *v = malloc(sizeof(float) * n);
    float *ref = aligned_alloc(64, sizeof(float) * n), *ref_v = aligned_alloc(64, sizeof(float) * n);
    float *buf = malloc(sizeof(float) * (pn + 2 * guard)), *buf_v = malloc(sizeof(float) * (pn + 2 * guard));
    EXPECT(e && v && ref && ref_v && buf && buf_v);
    for (size_t i = 0; i < n; ++i) {
        e[i] = 0.5f + (float)(i % 97) / 97.0f;
        v[i] = 1e-4f * (1.0f + (float)(i % 89) / 89.0f);
    }
    fc_recon_params p;
    EXPECT_OK(fc_recon_default_params(&geom, &p));
    p.basis = FC_BASIS_BSPLINE3;
    EXPECT_OK(fc_dual_default_spec(p.basis, &p.dual));
    p.mode = mode;
    const int64_t cs[4] = {(int64_t)(NH * img), (int64_t)img, W, 1};
    const fc_view4f ev = {e, {NH, NH, H, W}, {cs[0], cs[1], cs[2], cs[3]}};
    const fc_view4f vv = {v, {NH, NH, H, W}, {cs[0], cs[1], cs[2], cs[3]}};
    fc_view4f_mut o = {ref, {NH, NH, H, W}, {cs[0], cs[1], cs[2], cs[3]}};
    fc_view4f_mut ov = {ref_v, {NH, NH, H, W}, {cs[0], cs[1], cs[2], cs[3]}};
    EXPECT_OK(fc_reconstruct(&geom, &p, &ev, with_var ? &vv : NULL, &o, with_var ? &ov : NULL));
    for (int P = 0; P < NH; ++P) {
        for (int Q = 0; Q < NH; ++Q) {
            for (int row = 0; row < H; ++row) {
                for (int col = 0; col < W; ++col) {
                    const size_t at = ((size_t)(P * NH + Q) * H + (size_t)row) * W + (size_t)col;
                    EXPECT(isnan(ref[at]) == expect_nan(P, Q, row, col));
                    EXPECT(!with_var || isnan(ref_v[at]) == expect_nan(P, Q, row, col));
                }
            }
        }
    }
    for (size_t shift = 0; shift <= 16; ++shift) {
        for (size_t i = 0; i < pn + 2 * guard; ++i) {
            buf[i] = buf_v[i] = SENT;
        }
        const int64_t ps[4] = {(int64_t)(NH * pimg), (int64_t)pimg, (int64_t)prow, 1};
        fc_view4f_mut po = {buf + guard / 2 + shift, {NH, NH, H, W}, {ps[0], ps[1], ps[2], ps[3]}};
        fc_view4f_mut pov = {buf_v + guard / 2 + shift, {NH, NH, H, W}, {ps[0], ps[1], ps[2], ps[3]}};
        EXPECT_OK(fc_reconstruct(&geom, &p, &ev, with_var ? &vv : NULL, &po, with_var ? &pov : NULL));
        for (size_t i = 0; i < pn + 2 * guard; ++i) { /* every element inside the rows: the reference's bits */
            const int64_t k = (int64_t)i - (int64_t)(guard / 2 + shift);
            const int inside = k >= 0 && (size_t)k < pn && (size_t)k % prow < W;
            if (!inside) {
                EXPECT(buf[i] == SENT && buf_v[i] == SENT);
                continue;
            }
            const size_t at = (size_t)k / prow * W + (size_t)k % prow;
            EXPECT(memcmp(&buf[i], &ref[at], sizeof(float)) == 0);
            EXPECT(!with_var || memcmp(&buf_v[i], &ref_v[at], sizeof(float)) == 0);
        }
    }
    free(e);
    free(v);
    free(ref);
    free(ref_v);
    free(buf);
    free(buf_v);
}

int main(void)
{
    run(FC_RECON_EXACT, 0);
    run(FC_RECON_APPROX, 1);
    TEST_DONE();
}
