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

/* Header: the part, its required attributes, the channels and the caller's attributes. */
static exr_result_t define_part(exr_context_t ctx, const fc_exr_image *img, const char **what)
{
    int part = 0;
    exr_result_t rc = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part);
    if (rc == EXR_ERR_SUCCESS) {
        rc = exr_initialize_required_attr_simple(ctx, part, img->width, img->height,
                                                 fc_exr_core_compression(img->compression));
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
        rc = define_part(ctx, img, &what);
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

/* -- row by row ------------------------------------------------------------------------------------------------ */

struct fc_exr_row_writer {
    fc_atomic_file file;
    bool file_open;
    write_state ws;
    exr_context_t ctx;
    exr_encode_pipeline_t enc;
    bool started, failed;
    int32_t width, height, next_y;
    size_t channel_count;
    char **names;      /* the caller's channel order */
    size_t *source_of; /* enc.channels[k] is the caller's channel source_of[k] (the file sorts them by name) */
    char *path;
};

/* Free everything; a file not committed is removed (no write reaches it any more: write_fn sees io_rc). */
static void rows_free(fc_exr_row_writer *w)
{
    if (w->started) {
        (void)exr_encoding_destroy(w->ctx, &w->enc);
    }
    if (w->ctx) {
        if (w->ws.io_rc == FC_OK) {
            w->ws.io_rc = FC_ERR_IO;
        }
        (void)exr_finish(&w->ctx);
    }
    if (w->file_open) {
        fc_atomic_discard(&w->file);
    }
    for (size_t i = 0; w->names && i < w->channel_count; i++) {
        free(w->names[i]);
    }
    free(w->names);
    free(w->source_of);
    free(w->path);
    free(w);
}

/* The message and result of a failed library call on w (an I/O failure of the file decides the code). */
static fc_result rows_error(fc_exr_row_writer *w, exr_result_t rc, const fc_exr_errsink *sink, char *err, size_t errlen)
{
    w->failed = true;
    if (w->ws.io_rc != FC_OK) {
        if (err && errlen) {
            snprintf(err, errlen, "%s", w->ws.io_err);
        }
        return w->ws.io_rc;
    }
    fc_file_error(err, errlen, w->path, 0, "%s", fc_exr_reason(sink, rc));
    return rc == EXR_ERR_OUT_OF_MEMORY ? FC_ERR_NO_MEMORY : FC_ERR_IO;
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
    fc_result frc = check_image(path, img, false, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    if (img->compression != FC_EXR_NONE) {
        fc_file_error(err, errlen, path, 0, "a file written row by row is uncompressed (FC_EXR_NONE)");
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_exr_row_writer *w = calloc(1, sizeof *w);
    if (!w) {
        return FC_ERR_NO_MEMORY;
    }
    w->width = img->width, w->height = img->height, w->channel_count = img->channel_count;
    w->names = calloc(img->channel_count, sizeof *w->names);
    w->source_of = calloc(img->channel_count, sizeof *w->source_of);
    w->path = strdup(path);
    bool ok = w->names && w->source_of && w->path;
    for (size_t i = 0; ok && i < img->channel_count; i++) {
        ok = (w->names[i] = strdup(img->channels[i].name)) != NULL;
    }
    if (!ok) {
        rows_free(w);
        return FC_ERR_NO_MEMORY;
    }
    frc = fc_atomic_open(&w->file, path, err, errlen);
    if (frc != FC_OK) {
        rows_free(w);
        return frc;
    }
    w->file_open = true;
    w->ws = (write_state){.file = &w->file, .io_rc = FC_OK};
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = fc_exr_capture_error;
    init.user_data = &w->ws;
    init.write_fn = write_fn;
    const char *what = NULL;
    exr_result_t rc = exr_start_write(&w->ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rc == EXR_ERR_SUCCESS) {
        rc = define_part(w->ctx, img, &what);
    }
    if (rc == EXR_ERR_SUCCESS) {
        rc = exr_write_header(w->ctx);
    }
    fc_exr_capture_to(NULL);
    if (rc != EXR_ERR_SUCCESS) {
        fc_result r;
        if (w->ws.io_rc == FC_OK && what) {
            fc_file_error(err, errlen, path, 0, "\"%s\": %s", what, fc_exr_reason(&sink, rc));
            r = FC_ERR_INVALID_ARGUMENT;
        } else {
            r = rows_error(w, rc, &sink, err, errlen);
        }
        rows_free(w);
        return r;
    }
    *out = w;
    return FC_OK;
}

/* Map the encoder's channels (the file's order) to the caller's. */
static void map_channels(fc_exr_row_writer *w)
{
    for (int16_t c = 0; c < w->enc.channel_count; c++) {
        for (size_t i = 0; i < w->channel_count; i++) {
            if (strcmp(w->enc.channels[c].channel_name, w->names[i]) == 0) {
                w->source_of[c] = i;
            }
        }
    }
}

fc_result fc_exr_rows_write(fc_exr_row_writer *w, const void *const *rows, int32_t count, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!w || !rows) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (w->failed || count < 0 || count > w->height - w->next_y) {
        if (w->failed) {
            fc_file_error(err, errlen, w->path, 0, "an earlier write failed");
        } else {
            fc_file_error(err, errlen, w->path, 0, "%d more rows do not fit (%d of %d written)", (int)count,
                          (int)w->next_y, (int)w->height);
        }
        return FC_ERR_STATE;
    }
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    size_t row_bytes = (size_t)w->width * 4;
    exr_result_t rc = EXR_ERR_SUCCESS;
    for (int32_t r = 0; rc == EXR_ERR_SUCCESS && r < count; r++) {
        exr_chunk_info_t cinfo;
        rc = exr_write_scanline_chunk_info(w->ctx, 0, w->next_y, &cinfo); /* uncompressed: one line per chunk */
        if (rc == EXR_ERR_SUCCESS) {
            rc = w->started ? exr_encoding_update(w->ctx, 0, &cinfo, &w->enc)
                            : exr_encoding_initialize(w->ctx, 0, &cinfo, &w->enc);
        }
        if (rc != EXR_ERR_SUCCESS) {
            break;
        }
        if (!w->started) {
            map_channels(w);
        }
        for (int16_t c = 0; c < w->enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = &w->enc.channels[c];
            ch->user_bytes_per_element = 4;
            ch->user_data_type = ch->data_type == EXR_PIXEL_UINT ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT;
            ch->user_pixel_stride = 4;
            ch->user_line_stride = (int32_t)row_bytes;
            ch->encode_from_ptr = (const uint8_t *)rows[w->source_of[c]] + (size_t)r * row_bytes;
        }
        if (!w->started) {
            rc = exr_encoding_choose_default_routines(w->ctx, 0, &w->enc);
            w->started = true;
        }
        if (rc == EXR_ERR_SUCCESS) {
            rc = exr_encoding_run(w->ctx, 0, &w->enc);
        }
        if (rc == EXR_ERR_SUCCESS) {
            w->next_y++;
        }
    }
    fc_exr_capture_to(NULL);
    return rc == EXR_ERR_SUCCESS ? FC_OK : rows_error(w, rc, &sink, err, errlen);
}

fc_result fc_exr_rows_commit(fc_exr_row_writer *w, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!w) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (w->failed || w->next_y != w->height) {
        if (w->failed) {
            fc_file_error(err, errlen, w->path, 0, "an earlier write failed");
        } else {
            fc_file_error(err, errlen, w->path, 0, "only %d of %d rows were written", (int)w->next_y, (int)w->height);
        }
        rows_free(w);
        return FC_ERR_STATE;
    }
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    exr_result_t rc = w->started ? exr_encoding_destroy(w->ctx, &w->enc) : EXR_ERR_SUCCESS;
    w->started = false;
    exr_result_t frc = exr_finish(&w->ctx); /* writes the chunk offset table */
    fc_exr_capture_to(NULL);
    if (rc == EXR_ERR_SUCCESS) {
        rc = frc;
    }
    fc_result r = rc == EXR_ERR_SUCCESS && w->ws.io_rc == FC_OK ? FC_OK : rows_error(w, rc, &sink, err, errlen);
    if (r == FC_OK) { /* the header and the offset table of every line parse */
        fc_exr_reader *rd = NULL;
        char why[512] = "";
        r = fc_exr_open(w->file.tmp_path, &rd, why, sizeof why);
        fc_exr_close(rd);
        if (r != FC_OK) {
            fc_file_error(err, errlen, w->path, 0, "the file just written does not read back: %s", why);
        }
    }
    if (r == FC_OK) {
        r = fc_atomic_commit(&w->file, err, errlen);
        w->file_open = false;
    }
    rows_free(w);
    return r;
}

void fc_exr_rows_discard(fc_exr_row_writer *w)
{
    if (w) {
        rows_free(w);
    }
}
