/* SPDX-License-Identifier: MIT */
/* Writing a scanline OpenEXR image with OpenEXRCore through an atomic file. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "exr/atomic_file.h"
#include "exr/exr_internal.h"

/* The context's user data: the file and its first write failure, which decides the result code (a full disk must
 * say so, not "the library failed"). */
typedef struct write_state {
    fc_atomic_file *file;
    fc_result io_rc;
    char io_err[512];
} write_state;

static int64_t write_fn(exr_const_context_t ctxt, void *user, const void *buf, uint64_t size, uint64_t offset,
                        exr_stream_error_func_ptr_t error_cb)
{
    write_state *ws = user;
    if (ws->io_rc != FC_OK) {
        return -1;
    }
    ws->io_rc = fc_atomic_pwrite(ws->file, buf, size, offset, ws->io_err, sizeof ws->io_err);
    if (ws->io_rc != FC_OK) {
        error_cb(ctxt, EXR_ERR_WRITE_IO, "%s", ws->io_err);
        return -1;
    }
    return (int64_t)size;
}

/* need_data: the channels must carry their buffers (a whole-image write; the row writer takes them later). */
static fc_result check_image(const char *path, const fc_exr_image *img, bool need_data, char *err, size_t errlen)
{
    if (img->width <= 0 || img->height <= 0) {
        fc_file_error(err, errlen, path, 0, "image size %dx%d is not positive", (int)img->width, (int)img->height);
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (img->channel_count == 0 || !img->channels) {
        fc_file_error(err, errlen, path, 0, "an image needs at least one channel");
        return FC_ERR_INVALID_ARGUMENT;
    }
    if ((unsigned)img->compression > FC_EXR_PIZ) {
        fc_file_error(err, errlen, path, 0, "unknown compression %d", (int)img->compression);
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t i = 0; i < img->channel_count; i++) {
        const fc_exr_channel *c = &img->channels[i];
        if (!c->name || !c->name[0] || (need_data && !c->data) || (unsigned)c->type > FC_EXR_FLOAT) {
            fc_file_error(err, errlen, path, 0, "channel %zu needs a name, a type and a buffer", i);
            return FC_ERR_INVALID_ARGUMENT;
        }
        for (size_t j = 0; j < i; j++) {
            if (strcmp(c->name, img->channels[j].name) == 0) {
                fc_file_error(err, errlen, path, 0, "channel \"%s\" is given twice", c->name);
                return FC_ERR_INVALID_ARGUMENT;
            }
        }
    }
    for (size_t i = 0; i < img->attr_count; i++) {
        const fc_exr_attr *a = &img->attrs[i];
        if (!a->name || !a->name[0] || fc_exr_is_required_attr(a->name)) {
            fc_file_error(err, errlen, path, 0, "attribute %zu: \"%s\" is not a free attribute name", i,
                          a->name ? a->name : "");
            return FC_ERR_INVALID_ARGUMENT;
        }
        bool vector = a->type == FC_EXR_ATTR_FLOATS || a->type == FC_EXR_ATTR_INT64S || a->type == FC_EXR_ATTR_DOUBLES;
        if ((unsigned)a->type > FC_EXR_ATTR_DOUBLES ||
            (vector && (a->count < 0 || (a->count > 0 && !a->value.floats))) ||
            (a->type == FC_EXR_ATTR_STRING && !a->value.s)) {
            fc_file_error(err, errlen, path, 0, "attribute \"%s\" has no valid type or value", a->name);
            return FC_ERR_INVALID_ARGUMENT;
        }
        for (size_t j = 0; j < i; j++) {
            if (strcmp(a->name, img->attrs[j].name) == 0) {
                fc_file_error(err, errlen, path, 0, "attribute \"%s\" is given twice", a->name);
                return FC_ERR_INVALID_ARGUMENT;
            }
        }
    }
    return FC_OK;
}

/* A 64-bit vector as little-endian bytes (the file's byte order whatever the host's). */
static exr_result_t set_vector64(exr_context_t ctx, int part, const fc_exr_attr *a)
{
    size_t n = (size_t)a->count;
    uint8_t *bytes = malloc(n * 8 + 1);
    if (!bytes) {
        return EXR_ERR_OUT_OF_MEMORY;
    }
    for (size_t i = 0; i < n; i++) {
        uint64_t v;
        if (a->type == FC_EXR_ATTR_INT64S) {
            memcpy(&v, &a->value.int64s[i], 8);
        } else {
            memcpy(&v, &a->value.doubles[i], 8);
        }
        for (int b = 0; b < 8; b++) {
            bytes[i * 8 + (size_t)b] = (uint8_t)(v >> (8 * b));
        }
    }
    const char *type = a->type == FC_EXR_ATTR_INT64S ? FC_EXR_INT64_VECTOR : FC_EXR_DOUBLE_VECTOR;
    exr_result_t rc = exr_attr_set_user(ctx, part, a->name, type, (int32_t)(n * 8), bytes);
    free(bytes);
    return rc;
}

static exr_result_t set_attr(exr_context_t ctx, int part, const fc_exr_attr *a)
{
    switch (a->type) {
    case FC_EXR_ATTR_STRING:
        return exr_attr_set_string(ctx, part, a->name, a->value.s);
    case FC_EXR_ATTR_INT:
        return exr_attr_set_int(ctx, part, a->name, a->value.i);
    case FC_EXR_ATTR_DOUBLE:
        return exr_attr_set_double(ctx, part, a->name, a->value.d);
    case FC_EXR_ATTR_V2I: {
        exr_attr_v2i_t v = {.x = a->value.v2i[0], .y = a->value.v2i[1]};
        return exr_attr_set_v2i(ctx, part, a->name, &v);
    }
    case FC_EXR_ATTR_FLOATS:
        return exr_attr_set_float_vector(ctx, part, a->name, a->count, a->value.floats);
    case FC_EXR_ATTR_INT64S:
    case FC_EXR_ATTR_DOUBLES:
        return set_vector64(ctx, part, a);
    }
    return EXR_ERR_INVALID_ARGUMENT;
}

/* Header: the part, its required attributes, the channels and the caller's attributes; tile_w > 0 makes it a tiled
 * part of one level with tiles tile_w × tile_h written in any order (line order RANDOM_Y). */
static exr_result_t define_part(exr_context_t ctx, const fc_exr_image *img, int32_t tile_w, int32_t tile_h,
                                const char **what)
{
    int part = 0;
    exr_result_t rc = exr_add_part(ctx, NULL, tile_w > 0 ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE, &part);
    if (rc == EXR_ERR_SUCCESS) {
        rc = exr_initialize_required_attr_simple(ctx, part, img->width, img->height,
                                                 fc_exr_core_compression(img->compression));
    }
    if (rc == EXR_ERR_SUCCESS && tile_w > 0) {
        rc = exr_set_tile_descriptor(ctx, part, (uint32_t)tile_w, (uint32_t)tile_h, EXR_TILE_ONE_LEVEL,
                                     EXR_TILE_ROUND_DOWN);
        if (rc == EXR_ERR_SUCCESS) {
            rc = exr_set_lineorder(ctx, part, EXR_LINEORDER_RANDOM_Y);
        }
    }
    for (size_t i = 0; rc == EXR_ERR_SUCCESS && i < img->channel_count; i++) {
        *what = img->channels[i].name;
        rc = exr_add_channel(ctx, part, img->channels[i].name, fc_exr_pixel_type(img->channels[i].type),
                             EXR_PERCEPTUALLY_LINEAR, 1, 1);
    }
    for (size_t i = 0; rc == EXR_ERR_SUCCESS && i < img->attr_count; i++) {
        *what = img->attrs[i].name;
        rc = set_attr(ctx, part, &img->attrs[i]);
    }
    if (rc == EXR_ERR_SUCCESS) {
        *what = NULL;
    }
    return rc;
}

static const fc_exr_channel *find_channel(const fc_exr_image *img, const char *name)
{
    for (size_t i = 0; i < img->channel_count; i++) {
        if (strcmp(img->channels[i].name, name) == 0) {
            return &img->channels[i];
        }
    }
    return NULL;
}

/* Encode every chunk of scanlines from the caller's planar float / uint32 buffers. */
static exr_result_t write_pixels(exr_context_t ctx, const fc_exr_image *img)
{
    int32_t lines = 0;
    exr_result_t rc = exr_get_scanlines_per_chunk(ctx, 0, &lines);
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    bool started = false;
    size_t row_bytes = (size_t)img->width * 4;
    for (int32_t y = 0; rc == EXR_ERR_SUCCESS && y < img->height; y += lines) {
        exr_chunk_info_t cinfo;
        rc = exr_write_scanline_chunk_info(ctx, 0, y, &cinfo);
        if (rc != EXR_ERR_SUCCESS) {
            break;
        }
        rc = started ? exr_encoding_update(ctx, 0, &cinfo, &enc) : exr_encoding_initialize(ctx, 0, &cinfo, &enc);
        if (rc != EXR_ERR_SUCCESS) {
            break;
        }
        for (int16_t c = 0; c < enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = &enc.channels[c];
            const fc_exr_channel *src = find_channel(img, ch->channel_name);
            ch->user_bytes_per_element = 4;
            ch->user_data_type = (uint16_t)(src->type == FC_EXR_UINT ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT);
            ch->user_pixel_stride = 4;
            ch->user_line_stride = (int32_t)row_bytes;
            ch->encode_from_ptr = (const uint8_t *)src->data + (size_t)y * row_bytes;
        }
        if (!started) {
            rc = exr_encoding_choose_default_routines(ctx, 0, &enc);
            started = true;
        }
        if (rc == EXR_ERR_SUCCESS) {
            rc = exr_encoding_run(ctx, 0, &enc);
        }
    }
    if (started) {
        exr_result_t drc = exr_encoding_destroy(ctx, &enc);
        if (rc == EXR_ERR_SUCCESS) {
            rc = drc;
        }
    }
    return rc;
}

/* Decoded value `d` of a half channel from the source value `o`: round to nearest half (relative error 2^-11,
 * absolute 2^-25 in the subnormal range), infinity beyond the largest half. */
static bool half_matches(float o, float d)
{
    if (isnan(o)) {
        return isnan(d);
    }
    if (fabsf(o) >= 65520.0f) {
        return isinf(d) && signbit(d) == signbit(o);
    }
    return fabsf(d - o) <= ldexpf(fabsf(o), -11) + 3.0e-8f;
}

/* Read the written file back and compare every channel with the caller's buffers. */
static fc_result verify(const char *file, const char *path, const fc_exr_image *img, bool *same, char *err,
                        size_t errlen)
{
    size_t n = (size_t)img->width * (size_t)img->height;
    fc_exr_channel *back = calloc(img->channel_count, sizeof *back);
    fc_result rc = back ? FC_OK : FC_ERR_NO_MEMORY;
    for (size_t c = 0; rc == FC_OK && c < img->channel_count; c++) {
        back[c] = img->channels[c];
        back[c].data = malloc(n * 4);
        if (!back[c].data) {
            rc = FC_ERR_NO_MEMORY;
        }
    }
    fc_exr_reader *r = NULL;
    char why[512] = "";
    if (rc == FC_OK) {
        rc = fc_exr_open(file, &r, why, sizeof why);
    }
    if (rc == FC_OK) {
        rc = fc_exr_read(r, back, img->channel_count, why, sizeof why);
    }
    fc_exr_close(r);
    if (rc != FC_OK) {
        fc_file_error(err, errlen, path, 0, "the file just written does not read back: %s", why);
    }
    *same = rc == FC_OK;
    for (size_t c = 0; rc == FC_OK && *same && c < img->channel_count; c++) {
        if (img->channels[c].type != FC_EXR_HALF) {
            *same = memcmp(back[c].data, img->channels[c].data, n * 4) == 0;
            continue;
        }
        const float *o = img->channels[c].data, *d = back[c].data;
        for (size_t i = 0; *same && i < n; i++) {
            *same = half_matches(o[i], d[i]);
        }
    }
    for (size_t c = 0; back && c < img->channel_count; c++) {
        free(back[c].data);
    }
    free(back);
    return rc;
}

static fc_result write_once(const char *path, const fc_exr_image *img, bool *mismatch, char *err, size_t errlen);

fc_result fc_exr_write(const char *path, const fc_exr_image *img, char *err, size_t errlen)
{
    bool mismatch = false;
    fc_result rc = write_once(path, img, &mismatch, err, errlen);
    if (rc == FC_OK || !mismatch || img->compression == FC_EXR_NONE) {
        return rc;
    }
    /* OpenEXRCore 3.1 can store a chunk that did not compress as its transformed bytes (the read-back shows the
     * damage): write the image again uncompressed, which does not go through that path. */
    fc_exr_image plain = *img;
    plain.compression = FC_EXR_NONE;
    return write_once(path, &plain, &mismatch, err, errlen);
}

static fc_result write_once(const char *path, const fc_exr_image *img, bool *mismatch, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!path || !img) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result frc = check_image(path, img, true, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }

    fc_atomic_file file;
    frc = fc_atomic_open(&file, path, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    write_state ws = {.file = &file, .io_rc = FC_OK};
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = fc_exr_capture_error;
    init.user_data = &ws;
    init.write_fn = write_fn;

    exr_context_t ctx = NULL;
    const char *what = NULL;
    exr_result_t rc = exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rc == EXR_ERR_SUCCESS) {
        rc = define_part(ctx, img, 0, 0, &what);
    }
    if (rc == EXR_ERR_SUCCESS) {
        rc = exr_write_header(ctx);
    }
    if (rc == EXR_ERR_SUCCESS) {
        rc = write_pixels(ctx, img);
    }
    if (ctx) {
        exr_result_t frc2 = exr_finish(&ctx); /* writes the chunk offset table */
        if (rc == EXR_ERR_SUCCESS) {
            rc = frc2;
        }
    }
    fc_exr_capture_to(NULL);
    if (ws.io_rc != FC_OK) {
        if (err && errlen) {
            snprintf(err, errlen, "%s", ws.io_err);
        }
        fc_atomic_discard(&file);
        return ws.io_rc;
    }
    if (rc != EXR_ERR_SUCCESS) {
        if (what) {
            fc_file_error(err, errlen, path, 0, "\"%s\": %s", what, fc_exr_reason(&sink, rc));
        } else {
            fc_file_error(err, errlen, path, 0, "%s", fc_exr_reason(&sink, rc));
        }
        fc_atomic_discard(&file);
        return rc == EXR_ERR_OUT_OF_MEMORY ? FC_ERR_NO_MEMORY : FC_ERR_INVALID_ARGUMENT;
    }
    bool same = false;
    fc_result vrc = verify(file.tmp_path, path, img, &same, err, errlen);
    if (vrc != FC_OK || !same) {
        if (vrc == FC_OK) {
            fc_file_error(err, errlen, path, 0, "the pixels read back differ from those written (%s compression)",
                          img->compression == FC_EXR_NONE ? "no" : "lossless");
        }
        *mismatch = vrc == FC_OK;
        fc_atomic_discard(&file);
        return vrc != FC_OK ? vrc : FC_ERR_IO;
    }
    return fc_atomic_commit(&file, err, errlen);
}

/* -- piece by piece: rows top to bottom, or tiles in any order ------------------------------------------------ */

/* What the row writer and the tile writer share: the file, the context, the encoder and the caller's channels. */
typedef struct piece_writer {
    fc_atomic_file file;
    bool file_open;
    write_state ws;
    exr_context_t ctx;
    exr_encode_pipeline_t enc;
    bool started, failed;
    int32_t width, height;
    size_t channel_count;
    char **names;      /* the caller's channel order */
    size_t *source_of; /* enc.channels[k] is the caller's channel source_of[k] (the file sorts them by name) */
    const void **rows; /* the row writer's per-channel pointers into the caller's rows */
    char *path;
} piece_writer;

struct fc_exr_row_writer {
    piece_writer p;
    int32_t next_y;
};

struct fc_exr_tile_writer {
    piece_writer p;
    int32_t tile_w, tile_h, tiles_x, tiles_y;
    size_t remaining; /* tiles not yet written */
    uint8_t *written; /* one flag per tile, row-major */
};

/* Free what the piece writer holds (not p itself); a file not committed is removed (no write reaches it any more:
 * write_fn sees io_rc). */
static void piece_free(piece_writer *p)
{
    if (p->started) {
        (void)exr_encoding_destroy(p->ctx, &p->enc);
    }
    if (p->ctx) {
        if (p->ws.io_rc == FC_OK) {
            p->ws.io_rc = FC_ERR_IO;
        }
        (void)exr_finish(&p->ctx);
    }
    if (p->file_open) {
        fc_atomic_discard(&p->file);
    }
    for (size_t i = 0; p->names && i < p->channel_count; i++) {
        free(p->names[i]);
    }
    free(p->names);
    free(p->source_of);
    free(p->rows);
    free(p->path);
}

/* The message and result of a failed library call on p (an I/O failure of the file decides the code). */
static fc_result piece_error(piece_writer *p, exr_result_t rc, const fc_exr_errsink *sink, char *err, size_t errlen)
{
    p->failed = true;
    if (p->ws.io_rc != FC_OK) {
        if (err && errlen) {
            snprintf(err, errlen, "%s", p->ws.io_err);
        }
        return p->ws.io_rc;
    }
    fc_file_error(err, errlen, p->path, 0, "%s", fc_exr_reason(sink, rc));
    return rc == EXR_ERR_OUT_OF_MEMORY ? FC_ERR_NO_MEMORY : FC_ERR_IO;
}

/* Check the description, create the temporary file and write the header (tile_w > 0: tiled). On failure p holds
 * what piece_free releases. */
static fc_result piece_begin(piece_writer *p, const char *path, const fc_exr_image *img, int32_t tile_w, int32_t tile_h,
                             char *err, size_t errlen)
{
    fc_result frc = check_image(path, img, false, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    if (img->compression != FC_EXR_NONE) {
        fc_file_error(err, errlen, path, 0, "a file written piece by piece is uncompressed (FC_EXR_NONE)");
        return FC_ERR_INVALID_ARGUMENT;
    }
    p->width = img->width, p->height = img->height, p->channel_count = img->channel_count;
    p->names = calloc(img->channel_count, sizeof *p->names);
    p->source_of = calloc(img->channel_count, sizeof *p->source_of);
    p->rows = calloc(img->channel_count, sizeof *p->rows);
    p->path = strdup(path);
    bool ok = p->names && p->source_of && p->rows && p->path;
    for (size_t i = 0; ok && i < img->channel_count; i++) {
        ok = (p->names[i] = strdup(img->channels[i].name)) != NULL;
    }
    if (!ok) {
        return FC_ERR_NO_MEMORY;
    }
    frc = fc_atomic_open(&p->file, path, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    p->file_open = true;
    p->ws = (write_state){.file = &p->file, .io_rc = FC_OK};
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = fc_exr_capture_error;
    init.user_data = &p->ws;
    init.write_fn = write_fn;
    const char *what = NULL;
    exr_result_t rc = exr_start_write(&p->ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rc == EXR_ERR_SUCCESS) {
        rc = define_part(p->ctx, img, tile_w, tile_h, &what);
    }
    if (rc == EXR_ERR_SUCCESS) {
        rc = exr_write_header(p->ctx);
    }
    fc_exr_capture_to(NULL);
    if (rc == EXR_ERR_SUCCESS) {
        return FC_OK;
    }
    if (p->ws.io_rc == FC_OK && what) {
        fc_file_error(err, errlen, path, 0, "\"%s\": %s", what, fc_exr_reason(&sink, rc));
        return FC_ERR_INVALID_ARGUMENT;
    }
    return piece_error(p, rc, &sink, err, errlen);
}

/* Encode one chunk (cinfo) from planes[c] (the caller's channel order), rows of `line` elements. */
static exr_result_t piece_encode(piece_writer *p, exr_chunk_info_t *cinfo, const void *const *planes, size_t line)
{
    exr_result_t rc = p->started ? exr_encoding_update(p->ctx, 0, cinfo, &p->enc)
                                 : exr_encoding_initialize(p->ctx, 0, cinfo, &p->enc);
    if (rc != EXR_ERR_SUCCESS) {
        return rc;
    }
    if (!p->started) { /* map the encoder's channels (the file's order) to the caller's */
        for (int16_t c = 0; c < p->enc.channel_count; c++) {
            for (size_t i = 0; i < p->channel_count; i++) {
                if (strcmp(p->enc.channels[c].channel_name, p->names[i]) == 0) {
                    p->source_of[c] = i;
                }
            }
        }
    }
    for (int16_t c = 0; c < p->enc.channel_count; c++) {
        exr_coding_channel_info_t *ch = &p->enc.channels[c];
        ch->user_bytes_per_element = 4;
        ch->user_data_type = ch->data_type == EXR_PIXEL_UINT ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT;
        ch->user_pixel_stride = 4;
        ch->user_line_stride = (int32_t)(line * 4);
        ch->encode_from_ptr = planes[p->source_of[c]];
    }
    if (!p->started) {
        rc = exr_encoding_choose_default_routines(p->ctx, 0, &p->enc);
        p->started = true;
    }
    return rc == EXR_ERR_SUCCESS ? exr_encoding_run(p->ctx, 0, &p->enc) : rc;
}

/* Finish (offset table), check that the header and every chunk's offset parse, fsync and rename into place. */
static fc_result piece_commit(piece_writer *p, char *err, size_t errlen)
{
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    exr_result_t rc = p->started ? exr_encoding_destroy(p->ctx, &p->enc) : EXR_ERR_SUCCESS;
    p->started = false;
    exr_result_t frc = exr_finish(&p->ctx); /* writes the chunk offset table */
    fc_exr_capture_to(NULL);
    if (rc == EXR_ERR_SUCCESS) {
        rc = frc;
    }
    fc_result r = rc == EXR_ERR_SUCCESS && p->ws.io_rc == FC_OK ? FC_OK : piece_error(p, rc, &sink, err, errlen);
    if (r == FC_OK) {
        fc_exr_reader *rd = NULL;
        char why[512] = "";
        r = fc_exr_open(p->file.tmp_path, &rd, why, sizeof why);
        fc_exr_close(rd);
        if (r != FC_OK) {
            fc_file_error(err, errlen, p->path, 0, "the file just written does not read back: %s", why);
        }
    }
    if (r == FC_OK) {
        r = fc_atomic_commit(&p->file, err, errlen);
        p->file_open = false;
    }
    return r;
}

/* FC_ERR_STATE with a message when an earlier call failed. */
static fc_result piece_usable(const piece_writer *p, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (p->failed) {
        fc_file_error(err, errlen, p->path, 0, "an earlier write failed");
        return FC_ERR_STATE;
    }
    return FC_OK;
}

fc_result fc_exr_rows_begin(const char *path, const fc_exr_image *img, fc_exr_row_writer **out, char *err,
                            size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!path || !img || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    fc_exr_row_writer *w = calloc(1, sizeof *w);
    if (!w) {
        return FC_ERR_NO_MEMORY;
    }
    fc_result rc = piece_begin(&w->p, path, img, 0, 0, err, errlen);
    if (rc != FC_OK) {
        fc_exr_rows_discard(w);
        return rc;
    }
    *out = w;
    return FC_OK;
}

fc_result fc_exr_rows_write(fc_exr_row_writer *w, const void *const *rows, int32_t count, char *err, size_t errlen)
{
    if (!w || !rows) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result frc = piece_usable(&w->p, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    if (count < 0 || count > w->p.height - w->next_y) {
        fc_file_error(err, errlen, w->p.path, 0, "%d more rows do not fit (%d of %d written)", (int)count,
                      (int)w->next_y, (int)w->p.height);
        return FC_ERR_STATE;
    }
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    size_t row_bytes = (size_t)w->p.width * 4;
    exr_result_t rc = EXR_ERR_SUCCESS;
    for (int32_t r = 0; rc == EXR_ERR_SUCCESS && r < count; r++) {
        exr_chunk_info_t cinfo;
        rc = exr_write_scanline_chunk_info(w->p.ctx, 0, w->next_y, &cinfo); /* uncompressed: one line per chunk */
        for (size_t c = 0; c < w->p.channel_count; c++) {
            w->p.rows[c] = (const uint8_t *)rows[c] + (size_t)r * row_bytes;
        }
        if (rc == EXR_ERR_SUCCESS) {
            rc = piece_encode(&w->p, &cinfo, w->p.rows, (size_t)w->p.width);
        }
        if (rc == EXR_ERR_SUCCESS) {
            w->next_y++;
        }
    }
    fc_exr_capture_to(NULL);
    return rc == EXR_ERR_SUCCESS ? FC_OK : piece_error(&w->p, rc, &sink, err, errlen);
}

fc_result fc_exr_rows_commit(fc_exr_row_writer *w, char *err, size_t errlen)
{
    if (!w) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = piece_usable(&w->p, err, errlen);
    if (r == FC_OK && w->next_y != w->p.height) {
        fc_file_error(err, errlen, w->p.path, 0, "only %d of %d rows were written", (int)w->next_y, (int)w->p.height);
        r = FC_ERR_STATE;
    }
    if (r == FC_OK) {
        r = piece_commit(&w->p, err, errlen);
    }
    fc_exr_rows_discard(w);
    return r;
}

void fc_exr_rows_discard(fc_exr_row_writer *w)
{
    if (w) {
        piece_free(&w->p);
        free(w);
    }
}

fc_result fc_exr_tiles_begin(const char *path, const fc_exr_image *img, int32_t tile_width, int32_t tile_height,
                             fc_exr_tile_writer **out, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!path || !img || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    if (tile_width <= 0 || tile_height <= 0) {
        fc_file_error(err, errlen, path, 0, "tile size %dx%d is not positive", (int)tile_width, (int)tile_height);
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_exr_tile_writer *w = calloc(1, sizeof *w);
    if (!w) {
        return FC_ERR_NO_MEMORY;
    }
    fc_result rc = piece_begin(&w->p, path, img, tile_width, tile_height, err, errlen);
    if (rc == FC_OK) {
        w->tile_w = tile_width, w->tile_h = tile_height;
        w->tiles_x = (img->width + tile_width - 1) / tile_width;
        w->tiles_y = (img->height + tile_height - 1) / tile_height;
        w->remaining = (size_t)w->tiles_x * (size_t)w->tiles_y;
        w->written = calloc(w->remaining, 1);
        rc = w->written ? FC_OK : FC_ERR_NO_MEMORY;
    }
    if (rc != FC_OK) {
        fc_exr_tiles_discard(w);
        return rc;
    }
    *out = w;
    return FC_OK;
}

fc_result fc_exr_tiles_write(fc_exr_tile_writer *w, int32_t tx, int32_t ty, const void *const *planes, char *err,
                             size_t errlen)
{
    if (!w || !planes) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result frc = piece_usable(&w->p, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    if (tx < 0 || ty < 0 || tx >= w->tiles_x || ty >= w->tiles_y) {
        fc_file_error(err, errlen, w->p.path, 0, "tile (%d, %d) is outside the %dx%d tiles", (int)tx, (int)ty,
                      (int)w->tiles_x, (int)w->tiles_y);
        return FC_ERR_INVALID_ARGUMENT;
    }
    uint8_t *done = &w->written[(size_t)ty * (size_t)w->tiles_x + (size_t)tx];
    if (*done) {
        fc_file_error(err, errlen, w->p.path, 0, "tile (%d, %d) is already written", (int)tx, (int)ty);
        return FC_ERR_STATE;
    }
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    exr_chunk_info_t cinfo;
    exr_result_t rc = exr_write_tile_chunk_info(w->p.ctx, 0, tx, ty, 0, 0, &cinfo);
    if (rc == EXR_ERR_SUCCESS) {
        rc = piece_encode(&w->p, &cinfo, planes, (size_t)cinfo.width);
    }
    fc_exr_capture_to(NULL);
    if (rc != EXR_ERR_SUCCESS) {
        return piece_error(&w->p, rc, &sink, err, errlen);
    }
    *done = 1;
    w->remaining--;
    return FC_OK;
}

fc_result fc_exr_tiles_commit(fc_exr_tile_writer *w, char *err, size_t errlen)
{
    if (!w) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_result r = piece_usable(&w->p, err, errlen);
    if (r == FC_OK && w->remaining != 0) {
        fc_file_error(err, errlen, w->p.path, 0, "%zu of %d tiles are not written", w->remaining,
                      (int)(w->tiles_x * w->tiles_y));
        r = FC_ERR_STATE;
    }
    if (r == FC_OK) {
        r = piece_commit(&w->p, err, errlen);
    }
    fc_exr_tiles_discard(w);
    return r;
}

void fc_exr_tiles_discard(fc_exr_tile_writer *w)
{
    if (w) {
        piece_free(&w->p);
        free(w->written);
        free(w);
    }
}
