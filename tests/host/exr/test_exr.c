/* OpenEXR module: round trip of every channel and attribute type under every compression, refusal of missing or
 * mistyped channels, truncated and corrupt files, and a full disk (injected ENOSPC, and a real small tmpfs when
 * run as root) that leaves no partial file and keeps the previous one; the row and tile writers, region reads.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE /* mount(2), umount2(2), mkdtemp */
#include <dirent.h>
#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../common/check.h"
#include "filtercam/exr.h"

enum { W = 37, H = 23 }; /* not a multiple of any chunk height */

static char g_dir[256];
static float g_e[W * H], g_var[W * H], g_half[W * H];
static uint32_t g_raw[W * H];
static const int64_t g_stamps[3] = {INT64_C(1234567890123456789), -5, 0};
static const double g_exposures[3] = {1e-4, 1.0 / 3.0, 2.5};
static const float g_floats[2] = {0.5f, -7.25f};

static void fill(void)
{
    for (int i = 0; i < W * H; i++) {
        g_e[i] = (float)i * 1.0e-3f + 1.0f / 3.0f;
        g_var[i] = (float)(i % 17) * 2.5e-7f;
        g_raw[i] = (uint32_t)i * 2654435761u;
        g_half[i] = (float)(i % 2048) * 0.25f; /* exact in half precision */
    }
}

static fc_exr_image sample_image(fc_exr_compression comp, fc_exr_channel *ch, fc_exr_attr *at)
{
    ch[0] = (fc_exr_channel){"E", FC_EXR_FLOAT, g_e};
    ch[1] = (fc_exr_channel){"var", FC_EXR_FLOAT, g_var};
    ch[2] = (fc_exr_channel){"raw", FC_EXR_UINT, g_raw};
    ch[3] = (fc_exr_channel){"H", FC_EXR_HALF, g_half};
    at[0] = (fc_exr_attr){
        .name = "filtercam:calibration", .type = FC_EXR_ATTR_STRING, .count = 1, .value.s = "cal-2026-12-21"};
    at[1] = (fc_exr_attr){.name = "filtercam:pass", .type = FC_EXR_ATTR_INT, .count = 1, .value.i = -3};
    at[2] = (fc_exr_attr){.name = "filtercam:gain", .type = FC_EXR_ATTR_DOUBLE, .count = 1, .value.d = 1.0 / 7.0};
    at[3] = (fc_exr_attr){.name = "filtercam:position", .type = FC_EXR_ATTR_V2I, .count = 2, .value.v2i = {4, -2}};
    at[4] = (fc_exr_attr){.name = "filtercam:floats", .type = FC_EXR_ATTR_FLOATS, .count = 2, .value.floats = g_floats};
    at[5] = (fc_exr_attr){
        .name = "filtercam:timestamps_ns", .type = FC_EXR_ATTR_INT64S, .count = 3, .value.int64s = g_stamps};
    at[6] = (fc_exr_attr){
        .name = "filtercam:exposures_s", .type = FC_EXR_ATTR_DOUBLES, .count = 3, .value.doubles = g_exposures};
    return (fc_exr_image){
        .width = W, .height = H, .compression = comp, .channels = ch, .channel_count = 4, .attrs = at, .attr_count = 7};
}

static void path_in(char *buf, size_t len, const char *dir, const char *name)
{
    snprintf(buf, len, "%s/%s", dir, name);
}

/* Files in `dir` other than . and .. (a failed write must not leave its temporary file). */
static int entries(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    for (struct dirent *e; d && (e = readdir(d));) {
        n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    }
    if (d) {
        closedir(d);
    }
    return n;
}

static void test_round_trip(fc_exr_compression comp)
{
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(comp, ch, at);
    char path[320], err[512];
    path_in(path, sizeof path, g_dir, "round.exr");
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_OK);

    fc_exr_reader *r = NULL;
    EXPECT_EQ(fc_exr_open(path, &r, err, sizeof err), FC_OK);
    if (!r) {
        fprintf(stderr, "open: %s\n", err);
        return;
    }
    EXPECT_EQ(fc_exr_width(r), W);
    EXPECT_EQ(fc_exr_height(r), H);
    EXPECT_EQ(fc_exr_compression_of(r), comp);
    EXPECT_EQ(fc_exr_channel_count(r), 4);
    const char *name;
    fc_exr_type type;
    EXPECT_EQ(fc_exr_channel_at(r, 0, &name, &type), FC_OK); /* the file lists channels alphabetically */
    EXPECT(strcmp(name, "E") == 0 && type == FC_EXR_FLOAT);
    EXPECT_EQ(fc_exr_channel_at(r, 1, &name, &type), FC_OK);
    EXPECT(strcmp(name, "H") == 0 && type == FC_EXR_HALF);

    EXPECT_EQ(fc_exr_attr_count(r), 7);
    fc_exr_attr a;
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:calibration", FC_EXR_ATTR_STRING, &a, err, sizeof err), FC_OK);
    EXPECT(strcmp(a.value.s, "cal-2026-12-21") == 0);
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:pass", FC_EXR_ATTR_INT, &a, err, sizeof err), FC_OK);
    EXPECT_EQ(a.value.i, -3);
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:gain", FC_EXR_ATTR_DOUBLE, &a, err, sizeof err), FC_OK);
    EXPECT(a.value.d == 1.0 / 7.0);
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:position", FC_EXR_ATTR_V2I, &a, err, sizeof err), FC_OK);
    EXPECT(a.value.v2i[0] == 4 && a.value.v2i[1] == -2);
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:floats", FC_EXR_ATTR_FLOATS, &a, err, sizeof err), FC_OK);
    EXPECT(a.count == 2 && memcmp(a.value.floats, g_floats, sizeof g_floats) == 0);
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:timestamps_ns", FC_EXR_ATTR_INT64S, &a, err, sizeof err), FC_OK);
    EXPECT(a.count == 3 && memcmp(a.value.int64s, g_stamps, sizeof g_stamps) == 0);
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:exposures_s", FC_EXR_ATTR_DOUBLES, &a, err, sizeof err), FC_OK);
    EXPECT(a.count == 3 && memcmp(a.value.doubles, g_exposures, sizeof g_exposures) == 0);
    /* a wrong type and a missing name are errors that name the attribute */
    EXPECT_EQ(fc_exr_attr_get(r, "filtercam:pass", FC_EXR_ATTR_DOUBLE, &a, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "filtercam:pass") != NULL);
    EXPECT_EQ(fc_exr_attr_get(r, "nope", FC_EXR_ATTR_INT, &a, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "\"nope\"") != NULL && strstr(err, path) != NULL);

    static float e[W * H], v[W * H], h[W * H];
    static uint32_t raw[W * H];
    fc_exr_channel want[4] = {
        {"raw", FC_EXR_UINT, raw}, {"var", FC_EXR_FLOAT, v}, {"H", FC_EXR_HALF, h}, {"E", FC_EXR_FLOAT, e}};
    EXPECT_EQ(fc_exr_read(r, want, 4, err, sizeof err), FC_OK);
    EXPECT(memcmp(e, g_e, sizeof e) == 0);
    EXPECT(memcmp(v, g_var, sizeof v) == 0);
    EXPECT(memcmp(raw, g_raw, sizeof raw) == 0);
    EXPECT(memcmp(h, g_half, sizeof h) == 0);

    /* a subset is fine; a missing channel or a wrong type is refused by name */
    EXPECT_EQ(fc_exr_read(r, want + 3, 1, err, sizeof err), FC_OK);
    fc_exr_channel missing = {"Z", FC_EXR_FLOAT, e};
    EXPECT_EQ(fc_exr_read(r, &missing, 1, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "\"Z\" is missing") != NULL);
    fc_exr_channel mistyped = {"raw", FC_EXR_FLOAT, e};
    EXPECT_EQ(fc_exr_read(r, &mistyped, 1, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "\"raw\" is uint, expected float") != NULL);
    fc_exr_close(r);
}

/* Copy the first `keep` bytes of src to dst, optionally flipping the byte at `flip` (-1: none). */
static size_t copy_damaged(const char *src, const char *dst, long keep, long flip)
{
    FILE *in = fopen(src, "rb"), *out = fopen(dst, "wb");
    size_t total = 0;
    int c;
    for (long i = 0; in && out && (keep < 0 || i < keep) && (c = fgetc(in)) != EOF; i++, total++) {
        fputc(i == flip ? c ^ 0x5a : c, out);
    }
    if (in) {
        fclose(in);
    }
    if (out) {
        fclose(out);
    }
    return total;
}

/* Open and read every channel; the first failing step's result. */
static fc_result open_and_read(const char *path, char *err, size_t errlen)
{
    fc_exr_reader *r = NULL;
    fc_result rc = fc_exr_open(path, &r, err, errlen);
    if (rc != FC_OK) {
        return rc;
    }
    static float e[W * H], v[W * H], h[W * H];
    static uint32_t raw[W * H];
    fc_exr_channel want[4] = {
        {"raw", FC_EXR_UINT, raw}, {"var", FC_EXR_FLOAT, v}, {"H", FC_EXR_HALF, h}, {"E", FC_EXR_FLOAT, e}};
    rc = fc_exr_read(r, want, 4, err, errlen);
    fc_exr_close(r);
    return rc;
}

static void test_damaged_files(void)
{
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(FC_EXR_ZIP, ch, at);
    char path[320], bad[320], err[512];
    path_in(path, sizeof path, g_dir, "good.exr");
    path_in(bad, sizeof bad, g_dir, "bad.exr");
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_OK);
    size_t size = copy_damaged(path, bad, -1, -1);
    EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_OK);

    /* truncated anywhere: in the header, in the offset table, in the pixel data */
    long cuts[] = {3, 100, (long)size / 2, (long)size - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        copy_damaged(path, bad, cuts[i], -1);
        err[0] = '\0';
        EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_ERR_FORMAT);
        EXPECT(strstr(err, bad) != NULL);
    }
    /* a damaged byte in the compressed pixel data */
    copy_damaged(path, bad, -1, (long)size - 40);
    EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "truncated or corrupt") != NULL);
    /* not an OpenEXR file at all, and no file */
    FILE *f = fopen(bad, "wb");
    fputs("P6 not an image\n", f);
    fclose(f);
    EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "not a readable OpenEXR file") != NULL);
    unlink(bad);
    EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_ERR_IO);
    EXPECT(strstr(err, "No such file") != NULL);
    unlink(path);
}

static void test_bad_descriptions(void)
{
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(FC_EXR_ZIP, ch, at);
    char path[320], err[512];
    path_in(path, sizeof path, g_dir, "never.exr");
    ch[1].name = "E";
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "channel \"E\" is given twice") != NULL);
    ch[1].name = "var";
    at[0].name = "dataWindow";
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, "dataWindow") != NULL);
    at[0].name = "ok";
    img.width = 0;
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT_EQ(access(path, F_OK), -1);
    EXPECT_EQ(entries(g_dir), 0);
}

/* Fail with ENOSPC once `budget` bytes have been written. */
static int enospc_after(void *user, uint64_t offset, uint64_t size)
{
    return offset + size > *(uint64_t *)user ? ENOSPC : 0;
}

static void test_injected_enospc(void)
{
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(FC_EXR_NONE, ch, at);
    char path[320], err[512];
    path_in(path, sizeof path, g_dir, "full.exr");
    /* an earlier version of the file must survive the failed replacement */
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_OK);
    struct stat before, after;
    EXPECT_EQ(stat(path, &before), 0);
    uint64_t budgets[] = {0, 200, 4000};
    for (size_t i = 0; i < sizeof budgets / sizeof budgets[0]; i++) {
        fc_exr_set_write_fault(enospc_after, &budgets[i]);
        g_e[0] += 1.0f;
        EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_ERR_NO_SPACE);
        fc_exr_set_write_fault(NULL, NULL);
        EXPECT(strstr(err, path) != NULL && strstr(err, strerror(ENOSPC)) != NULL);
        EXPECT_EQ(entries(g_dir), 1); /* the old file, no temporary file */
        EXPECT_EQ(stat(path, &after), 0);
        EXPECT_EQ(after.st_ino, before.st_ino);
    }
    g_e[0] -= 3.0f;
    EXPECT_EQ(open_and_read(path, err, sizeof err), FC_OK);
    unlink(path);
}

/* A real full disk: a 64 KiB tmpfs (root only; skipped, with a note, elsewhere). */
static void test_tmpfs_enospc(void)
{
    char mnt[320], path[400], err[512];
    path_in(mnt, sizeof mnt, g_dir, "small");
    if (mkdir(mnt, 0700) != 0 || mount("tmpfs", mnt, "tmpfs", 0, "size=64k") != 0) {
        fprintf(stderr, "note: no tmpfs (%s): the real full-disk case is not run\n", strerror(errno));
        rmdir(mnt);
        return;
    }
    static float big[256 * 256];
    fc_exr_channel ch = {"E", FC_EXR_FLOAT, big};
    fc_exr_image img = {.width = 256, .height = 256, .compression = FC_EXR_NONE, .channels = &ch, .channel_count = 1};
    path_in(path, sizeof path, mnt, "frame.exr");
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_ERR_NO_SPACE);
    EXPECT(strstr(err, path) != NULL);
    EXPECT_EQ(entries(mnt), 0);
    img.width = img.height = 16; /* and the file system is usable again */
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_OK);
    unlink(path);
    EXPECT_EQ(umount2(mnt, MNT_DETACH), 0);
    rmdir(mnt);
}

/* A noisy 32 x 24 image pair (a simulated reading and its variance) whose first ZIP chunk OpenEXRCore 3.1 stores
 * damaged: the read-back must catch it and the written file must still hold exactly these pixels. */
static void test_incompressible_chunk(const char *fixture)
{
    static float pair[2][24 * 32];
    FILE *f = fopen(fixture, "rb");
    EXPECT(f != NULL);
    if (!f) {
        return;
    }
    EXPECT_EQ(fread(pair, sizeof pair, 1, f), 1);
    fclose(f);
    fc_exr_channel ch[2] = {{"E", FC_EXR_FLOAT, pair[0]}, {"var", FC_EXR_FLOAT, pair[1]}};
    fc_exr_image img = {.width = 32, .height = 24, .compression = FC_EXR_ZIP, .channels = ch, .channel_count = 2};
    char path[320], err[512];
    path_in(path, sizeof path, g_dir, "noisy.exr");
    EXPECT_EQ(fc_exr_write(path, &img, err, sizeof err), FC_OK);
    static float e[24 * 32], v[24 * 32];
    fc_exr_channel back[2] = {{"E", FC_EXR_FLOAT, e}, {"var", FC_EXR_FLOAT, v}};
    fc_exr_reader *r = NULL;
    EXPECT_EQ(fc_exr_open(path, &r, err, sizeof err), FC_OK);
    if (r) {
        EXPECT_EQ(fc_exr_read(r, back, 2, err, sizeof err), FC_OK);
        fc_exr_close(r);
    }
    EXPECT(memcmp(e, pair[0], sizeof e) == 0 && memcmp(v, pair[1], sizeof v) == 0);
    unlink(path);
}

static bool same_bytes(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    bool same = fa && fb;
    for (int ca = 0, cb = 0; same && ca != EOF;) {
        ca = fgetc(fa), cb = fgetc(fb);
        same = ca == cb;
    }
    if (fa) {
        fclose(fa);
    }
    if (fb) {
        fclose(fb);
    }
    return same;
}

/* Rows handed in batches (an empty one included) give the very file fc_exr_write() gives; a write failure, missing
 * rows and a discard leave nothing behind. */
static void test_row_writer(void)
{
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(FC_EXR_NONE, ch, at);
    char whole[320], rows[320], err[512];
    path_in(whole, sizeof whole, g_dir, "whole.exr");
    path_in(rows, sizeof rows, g_dir, "rows.exr");
    EXPECT_EQ(fc_exr_write(whole, &img, err, sizeof err), FC_OK);
    fc_exr_row_writer *w = NULL;
    EXPECT_EQ(fc_exr_rows_begin(rows, &img, &w, err, sizeof err), FC_OK);
    const int32_t batches[][2] = {{0, 1}, {1, 1}, {1, 8}, {8, H}};
    for (size_t b = 0; w && b < sizeof batches / sizeof batches[0]; b++) {
        int32_t y = batches[b][0];
        const void *planes[4] = {g_e + y * W, g_var + y * W, g_raw + y * W, g_half + y * W};
        EXPECT_EQ(fc_exr_rows_write(w, planes, batches[b][1] - y, err, sizeof err), FC_OK);
    }
    EXPECT_EQ(entries(g_dir), 2); /* whole.exr and the temporary file: nothing at rows.exr yet */
    EXPECT_EQ(fc_exr_rows_commit(w, err, sizeof err), FC_OK);
    EXPECT(same_bytes(whole, rows));
    EXPECT_EQ(open_and_read(rows, err, sizeof err), FC_OK);
    unlink(rows);

    img.compression = FC_EXR_ZIP;
    EXPECT_EQ(fc_exr_rows_begin(rows, &img, &w, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    img.compression = FC_EXR_NONE;
    const void *planes[4] = {g_e, g_var, g_raw, g_half};
    EXPECT_EQ(fc_exr_rows_begin(rows, &img, &w, err, sizeof err), FC_OK); /* missing rows: refused */
    EXPECT_EQ(fc_exr_rows_write(w, planes, H - 1, err, sizeof err), FC_OK);
    EXPECT_EQ(fc_exr_rows_write(w, planes, 2, err, sizeof err), FC_ERR_STATE);
    EXPECT_EQ(fc_exr_rows_commit(w, err, sizeof err), FC_ERR_STATE);
    EXPECT(strstr(err, "only 22 of 23 rows") != NULL);
    uint64_t budget = 3000; /* a full disk in the middle of the rows */
    EXPECT_EQ(fc_exr_rows_begin(rows, &img, &w, err, sizeof err), FC_OK);
    fc_exr_set_write_fault(enospc_after, &budget);
    EXPECT_EQ(fc_exr_rows_write(w, planes, H, err, sizeof err), FC_ERR_NO_SPACE);
    fc_exr_set_write_fault(NULL, NULL);
    EXPECT(strstr(err, strerror(ENOSPC)) != NULL);
    EXPECT_EQ(fc_exr_rows_write(w, planes, 1, err, sizeof err), FC_ERR_STATE);
    fc_exr_rows_discard(w);
    EXPECT_EQ(fc_exr_rows_begin(rows, &img, &w, err, sizeof err), FC_OK);
    fc_exr_rows_discard(w);
    EXPECT_EQ(entries(g_dir), 1); /* whole.exr only */
    unlink(whole);
}

enum { TW = 10, TH = 7 }; /* tiles cut at the right and bottom edges */

/* Write every tile of the sample image with a tile writer, last tile first (line order RANDOM_Y). */
static fc_result write_tiled(const char *path, char *err, size_t errlen)
{
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(FC_EXR_NONE, ch, at);
    fc_exr_tile_writer *w = NULL;
    fc_result rc = fc_exr_tiles_begin(path, &img, TW, TH, &w, err, errlen);
    static float e[TW * TH], v[TW * TH], h[TW * TH];
    static uint32_t raw[TW * TH];
    const void *planes[4] = {e, v, raw, h};
    for (int32_t ty = (H + TH - 1) / TH - 1; rc == FC_OK && ty >= 0; ty--) {
        for (int32_t tx = (W + TW - 1) / TW - 1; rc == FC_OK && tx >= 0; tx--) {
            int32_t tw = W - tx * TW < TW ? W - tx * TW : TW, th = H - ty * TH < TH ? H - ty * TH : TH;
            for (int32_t y = 0; y < th; y++) {
                size_t from = (size_t)(ty * TH + y) * W + (size_t)(tx * TW), to = (size_t)(y * tw);
                memcpy(e + to, g_e + from, (size_t)tw * 4);
                memcpy(v + to, g_var + from, (size_t)tw * 4);
                memcpy(raw + to, g_raw + from, (size_t)tw * 4);
                memcpy(h + to, g_half + from, (size_t)tw * 4);
            }
            rc = fc_exr_tiles_write(w, tx, ty, planes, err, errlen);
        }
    }
    if (rc != FC_OK) {
        fc_exr_tiles_discard(w);
        return rc;
    }
    return fc_exr_tiles_commit(w, err, errlen);
}

/* The region (x, y, w, h) of `path` equals the sample image's pixels there (channels E, raw, H). */
static bool region_matches(const char *path, int32_t x, int32_t y, int32_t w, int32_t h)
{
    fc_exr_reader *r = NULL;
    char err[512];
    static float e[W * H], hf[W * H];
    static uint32_t raw[W * H];
    fc_exr_channel want[3] = {{"H", FC_EXR_HALF, hf}, {"E", FC_EXR_FLOAT, e}, {"raw", FC_EXR_UINT, raw}};
    bool same = fc_exr_open(path, &r, err, sizeof err) == FC_OK &&
                fc_exr_read_region(r, x, y, w, h, want, 3, err, sizeof err) == FC_OK;
    for (int32_t j = 0; same && j < h; j++) {
        size_t from = (size_t)(y + j) * W + (size_t)x, to = (size_t)j * (size_t)w;
        same = memcmp(e + to, g_e + from, (size_t)w * 4) == 0 && memcmp(hf + to, g_half + from, (size_t)w * 4) == 0 &&
               memcmp(raw + to, g_raw + from, (size_t)w * 4) == 0;
    }
    fc_exr_close(r);
    return same;
}

/* Tiles handed in last first give the sample's pixels and attributes back, whole and by region (for tiled and
 * scanline files alike); a truncated or damaged tiled file is FC_ERR_FORMAT; a tile twice, outside, or missing
 * is refused and leaves nothing behind. */
static void test_tile_writer(void)
{
    char tiled[320], lines[320], bad[320], err[512];
    path_in(tiled, sizeof tiled, g_dir, "tiled.exr");
    path_in(lines, sizeof lines, g_dir, "lines.exr");
    path_in(bad, sizeof bad, g_dir, "bad.exr");
    EXPECT_EQ(write_tiled(tiled, err, sizeof err), FC_OK);
    fc_exr_channel ch[4];
    fc_exr_attr at[7];
    fc_exr_image img = sample_image(FC_EXR_PIZ, ch, at);
    EXPECT_EQ(fc_exr_write(lines, &img, err, sizeof err), FC_OK);
    fc_exr_reader *r = NULL;
    EXPECT_EQ(fc_exr_open(tiled, &r, err, sizeof err), FC_OK);
    int32_t tw = 0, th = 0;
    fc_exr_attr a;
    if (r) {
        fc_exr_tile_size(r, &tw, &th);
        EXPECT_EQ(fc_exr_width(r), W);
        EXPECT_EQ(fc_exr_height(r), H);
        EXPECT_EQ(fc_exr_attr_get(r, "filtercam:timestamps_ns", FC_EXR_ATTR_INT64S, &a, err, sizeof err), FC_OK);
        EXPECT(a.count == 3 && a.value.int64s[0] == g_stamps[0]);
        static float region[W * H];
        fc_exr_channel one = {"E", FC_EXR_FLOAT, region};
        EXPECT_EQ(fc_exr_read_region(r, 30, 20, 8, 3, &one, 1, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
        EXPECT_EQ(fc_exr_read_region(r, 0, 0, 0, 3, &one, 1, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    }
    fc_exr_close(r);
    EXPECT(tw == TW && th == TH);
    EXPECT(region_matches(tiled, 0, 0, W, H));
    EXPECT(region_matches(tiled, 3, 5, 20, 11)); /* across tiles, none whole */
    EXPECT(region_matches(tiled, 10, 7, 10, 7)); /* exactly one tile */
    EXPECT(region_matches(tiled, 36, 22, 1, 1)); /* the last pixel */
    EXPECT(region_matches(lines, 3, 5, 20, 11)); /* a scanline file by region */
    EXPECT(region_matches(lines, 0, 0, W, H));

    /* truncated: in the header, the offset table, the pixel data; a damaged offset */
    size_t size = copy_damaged(tiled, bad, -1, -1);
    long cuts[] = {3, 200, (long)size / 2, (long)size - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        copy_damaged(tiled, bad, cuts[i], -1);
        EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_ERR_FORMAT);
    }
    size_t chunks = 0, tiles = 0; /* bytes after the offset table: per tile 20 header bytes and 4+4+4+2 per pixel */
    for (int32_t y = 0; y < H; y += TH) {
        for (int32_t x = 0; x < W; x += TW) {
            chunks += 20 + (size_t)((W - x < TW ? W - x : TW) * (H - y < TH ? H - y : TH)) * 14;
            tiles++;
        }
    }
    copy_damaged(tiled, bad, -1, (long)(size - chunks - 8 * tiles + 7)); /* the first offset's top byte */
    EXPECT_EQ(open_and_read(bad, err, sizeof err), FC_ERR_FORMAT);
    unlink(bad);

    img.compression = FC_EXR_NONE;
    fc_exr_tile_writer *w = NULL;
    const void *planes[4] = {g_e, g_var, g_raw, g_half};
    unlink(tiled);
    EXPECT_EQ(fc_exr_tiles_begin(tiled, &img, 0, TH, &w, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    img.compression = FC_EXR_ZIP;
    EXPECT_EQ(fc_exr_tiles_begin(tiled, &img, TW, TH, &w, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    img.compression = FC_EXR_NONE;
    EXPECT_EQ(fc_exr_tiles_begin(tiled, &img, TW, TH, &w, err, sizeof err), FC_OK);
    EXPECT_EQ(fc_exr_tiles_write(w, 1, 0, planes, err, sizeof err), FC_OK);
    EXPECT_EQ(fc_exr_tiles_write(w, 1, 0, planes, err, sizeof err), FC_ERR_STATE);
    EXPECT_EQ(fc_exr_tiles_write(w, 4, 0, planes, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT_EQ(fc_exr_tiles_commit(w, err, sizeof err), FC_ERR_STATE);
    EXPECT(strstr(err, "15 of 16 tiles") != NULL);
    uint64_t budget = 3000; /* a full disk among the tiles */
    EXPECT_EQ(fc_exr_tiles_begin(tiled, &img, TW, TH, &w, err, sizeof err), FC_OK);
    fc_exr_set_write_fault(enospc_after, &budget);
    fc_result rc = FC_OK;
    for (int32_t t = 0; rc == FC_OK && t < 16; t++) {
        rc = fc_exr_tiles_write(w, t % 4, t / 4, planes, err, sizeof err);
    }
    fc_exr_set_write_fault(NULL, NULL);
    EXPECT_EQ(rc, FC_ERR_NO_SPACE);
    EXPECT_EQ(fc_exr_tiles_write(w, 0, 3, planes, err, sizeof err), FC_ERR_STATE);
    fc_exr_tiles_discard(w);
    EXPECT_EQ(entries(g_dir), 1); /* lines.exr only */
    unlink(lines);
}

int main(int argc, char **argv)
{
    fill();
    snprintf(g_dir, sizeof g_dir, "%s/fcexr.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(g_dir)) {
        return 1;
    }
    test_round_trip(FC_EXR_ZIP);
    test_round_trip(FC_EXR_NONE);
    test_round_trip(FC_EXR_RLE);
    test_round_trip(FC_EXR_ZIPS);
    test_round_trip(FC_EXR_PIZ);
    char round[320];
    path_in(round, sizeof round, g_dir, "round.exr");
    unlink(round);
    test_damaged_files();
    test_bad_descriptions();
    test_injected_enospc();
    test_row_writer();
    test_tile_writer();
    test_tmpfs_enospc();
    test_incompressible_chunk(argc > 2 ? argv[2] : "incompressible_chunk.f32");
    /* argv[1] (unless "-"): leave a sample file there for the external readers (exrheader, exrinfo, Python);
     * argv[2]: the fixture of test_incompressible_chunk */
    if (argc > 1 && strcmp(argv[1], "-") != 0) {
        fc_exr_channel ch[4];
        fc_exr_attr at[7];
        fc_exr_image img = sample_image(FC_EXR_ZIP, ch, at);
        char err[512];
        EXPECT_EQ(fc_exr_write(argv[1], &img, err, sizeof err), FC_OK);
        char tiled[512];
        snprintf(tiled, sizeof tiled, "%s.tiled.exr", argv[1]);
        EXPECT_EQ(write_tiled(tiled, err, sizeof err), FC_OK);
    }
    rmdir(g_dir);
    TEST_DONE();
}
