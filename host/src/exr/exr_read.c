/* SPDX-License-Identifier: MIT */
/* Reading a scanline or one-level tiled OpenEXR image with OpenEXRCore: header validation, typed attributes,
 * channel decoding of the whole image or a region. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "errmsg.h"
#include "exr/atomic_file.h"
#include "exr/exr_internal.h"

struct fc_exr_reader {
    fc_exr_errsink sink; /* the library's messages during this reader's calls */
    int fd;
    int64_t file_size;
    char *path;
    exr_context_t ctx;
    int32_t width, height, x0, y0;
    int32_t tile_w, tile_h; /* 0 for a scanline file */
    fc_exr_compression compression;
    const exr_attr_chlist_t *chlist;
    size_t attr_count;
    fc_exr_attr *attrs; /* the free attributes, decoded */
    void **owned;       /* the decoded 64-bit vectors */
    size_t owned_count;
};

static int64_t read_fn(exr_const_context_t ctxt, void *user, void *buf, uint64_t size, uint64_t offset,
                       exr_stream_error_func_ptr_t error_cb)
{
    fc_exr_reader *r = user;
    uint8_t *p = buf;
    uint64_t done = 0;
    while (done < size) {
        ssize_t n = pread(r->fd, p + done, size - done, (off_t)(offset + done));
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0) {
            error_cb(ctxt, EXR_ERR_READ_IO, "read failed: %s", strerror(errno));
            return -1;
        }
        if (n == 0) {
            break; /* end of file: the library reports the short read */
        }
        done += (uint64_t)n;
    }
    return (int64_t)done;
}

static int64_t size_fn(exr_const_context_t ctxt, void *user)
{
    return ((fc_exr_reader *)user)->file_size;
}

static fc_exr_compression from_core_compression(exr_compression_t c, bool *known)
{
    *known = true;
    switch (c) {
    case EXR_COMPRESSION_NONE:
        return FC_EXR_NONE;
    case EXR_COMPRESSION_RLE:
        return FC_EXR_RLE;
    case EXR_COMPRESSION_ZIPS:
        return FC_EXR_ZIPS;
    case EXR_COMPRESSION_ZIP:
        return FC_EXR_ZIP;
    case EXR_COMPRESSION_PIZ:
        return FC_EXR_PIZ;
    default:
        *known = false; /* lossy: readable, but reported as not one of ours */
        return FC_EXR_ZIP;
    }
}

/* Decode a user-typed 64-bit vector (little-endian) into an owned array. */
static fc_result decode_vector64(fc_exr_reader *r, const exr_attribute_t *a, fc_exr_attr *out)
{
    const exr_attr_opaquedata_t *o = a->opaque;
    if (o->size % 8 != 0) {
        return FC_ERR_FORMAT;
    }
    size_t n = (size_t)o->size / 8;
    uint64_t *vals = malloc(n * 8 + 8);
    void **owned = realloc(r->owned, (r->owned_count + 1) * sizeof *owned);
    if (!vals || !owned) {
        free(vals);
        if (owned) {
            r->owned = owned;
        }
        return FC_ERR_NO_MEMORY;
    }
    r->owned = owned;
    r->owned[r->owned_count++] = vals;
    const uint8_t *b = o->packed_data;
    for (size_t i = 0; i < n; i++) {
        uint64_t v = 0;
        for (int k = 0; k < 8; k++) {
            v |= (uint64_t)b[i * 8 + (size_t)k] << (8 * k);
        }
        vals[i] = v;
    }
    out->count = (int32_t)n;
    if (strcmp(a->type_name, FC_EXR_INT64_VECTOR) == 0) {
        out->type = FC_EXR_ATTR_INT64S;
        out->value.int64s = (const int64_t *)(const void *)vals;
    } else {
        out->type = FC_EXR_ATTR_DOUBLES;
        out->value.doubles = (const double *)(const void *)vals;
    }
    return FC_OK;
}

/* Translate one OpenEXR attribute; FC_ERR_UNSUPPORTED for a type this interface does not describe. */
static fc_result decode_attr(fc_exr_reader *r, const exr_attribute_t *a, fc_exr_attr *out)
{
    memset(out, 0, sizeof *out);
    out->name = a->name;
    out->count = 1;
    switch (a->type) {
    case EXR_ATTR_STRING:
        out->type = FC_EXR_ATTR_STRING;
        out->value.s = a->string->str ? a->string->str : "";
        return FC_OK;
    case EXR_ATTR_INT:
        out->type = FC_EXR_ATTR_INT;
        out->value.i = a->i;
        return FC_OK;
    case EXR_ATTR_DOUBLE:
        out->type = FC_EXR_ATTR_DOUBLE;
        out->value.d = a->d;
        return FC_OK;
    case EXR_ATTR_V2I:
        out->type = FC_EXR_ATTR_V2I;
        out->count = 2;
        out->value.v2i[0] = a->v2i->x;
        out->value.v2i[1] = a->v2i->y;
        return FC_OK;
    case EXR_ATTR_FLOAT_VECTOR:
        out->type = FC_EXR_ATTR_FLOATS;
        out->count = a->floatvector->length;
        out->value.floats = a->floatvector->arr;
        return FC_OK;
    case EXR_ATTR_OPAQUE:
        if (strcmp(a->type_name, FC_EXR_INT64_VECTOR) == 0 || strcmp(a->type_name, FC_EXR_DOUBLE_VECTOR) == 0) {
            return decode_vector64(r, a, out);
        }
        return FC_ERR_UNSUPPORTED;
    default:
        return FC_ERR_UNSUPPORTED;
    }
}

/* The header checks: one scanline or one-level tiled part, full-resolution channels; then the free attributes. */
static fc_result load_header(fc_exr_reader *r, char *err, size_t errlen)
{
    int parts = 0;
    exr_storage_t storage;
    exr_attr_box2i_t dw;
    exr_compression_t comp;
    if (exr_get_count(r->ctx, &parts) != EXR_ERR_SUCCESS || parts != 1 ||
        exr_get_storage(r->ctx, 0, &storage) != EXR_ERR_SUCCESS ||
        (storage != EXR_STORAGE_SCANLINE && storage != EXR_STORAGE_TILED)) {
        fc_file_error(err, errlen, r->path, 0, "not a single-part scanline or tiled OpenEXR image (%d parts)", parts);
        return FC_ERR_FORMAT;
    }
    if (storage == EXR_STORAGE_TILED) {
        uint32_t tw = 0, th = 0;
        exr_tile_level_mode_t level;
        exr_tile_round_mode_t round;
        if (exr_get_tile_descriptor(r->ctx, 0, &tw, &th, &level, &round) != EXR_ERR_SUCCESS ||
            level != EXR_TILE_ONE_LEVEL || tw == 0 || th == 0 || tw > INT32_MAX || th > INT32_MAX) {
            fc_file_error(err, errlen, r->path, 0, "a tiled image of more than one level (mipmap, ripmap) is not read");
            return FC_ERR_FORMAT;
        }
        r->tile_w = (int32_t)tw, r->tile_h = (int32_t)th;
    }
    if (exr_get_data_window(r->ctx, 0, &dw) != EXR_ERR_SUCCESS || exr_get_channels(r->ctx, 0, &r->chlist) ||
        exr_get_compression(r->ctx, 0, &comp) != EXR_ERR_SUCCESS) {
        fc_file_error(err, errlen, r->path, 0, "incomplete header: %s",
                      fc_exr_reason(&r->sink, EXR_ERR_MISSING_REQ_ATTR));
        return FC_ERR_FORMAT;
    }
    r->x0 = dw.min.x;
    r->y0 = dw.min.y;
    r->width = dw.max.x - dw.min.x + 1;
    r->height = dw.max.y - dw.min.y + 1;
    bool known;
    r->compression = from_core_compression(comp, &known);
    for (int i = 0; i < r->chlist->num_channels; i++) {
        const exr_attr_chlist_entry_t *c = &r->chlist->entries[i];
        if (c->x_sampling != 1 || c->y_sampling != 1) {
            fc_file_error(err, errlen, r->path, 0,
                          "channel \"%s\" is subsampled (%dx%d); only full-resolution "
                          "channels are read",
                          c->name.str, (int)c->x_sampling, (int)c->y_sampling);
            return FC_ERR_FORMAT;
        }
    }
    int32_t n = 0;
    if (exr_get_attribute_count(r->ctx, 0, &n) != EXR_ERR_SUCCESS || n < 0) {
        return FC_ERR_FORMAT;
    }
    r->attrs = calloc((size_t)n + 1, sizeof *r->attrs);
    if (!r->attrs) {
        return FC_ERR_NO_MEMORY;
    }
    for (int32_t i = 0; i < n; i++) {
        const exr_attribute_t *a = NULL;
        if (exr_get_attribute_by_index(r->ctx, 0, EXR_ATTR_LIST_FILE_ORDER, i, &a) != EXR_ERR_SUCCESS) {
            return FC_ERR_FORMAT;
        }
        if (fc_exr_is_required_attr(a->name)) {
            continue;
        }
        fc_result rc = decode_attr(r, a, &r->attrs[r->attr_count]);
        if (rc == FC_ERR_FORMAT) {
            fc_file_error(err, errlen, r->path, 0, "attribute \"%s\" of type %s is malformed", a->name, a->type_name);
            return rc;
        }
        if (rc == FC_ERR_NO_MEMORY) {
            return rc;
        }
        if (rc == FC_OK) {
            r->attr_count++;
        }
        /* Attributes of other types stay in the file and are not listed: this interface cannot describe them. */
    }
    return FC_OK;
}

fc_result fc_exr_open(const char *path, fc_exr_reader **out, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!path || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    fc_exr_reader *r = calloc(1, sizeof *r);
    if (!r || !(r->path = strdup(path))) {
        free(r);
        return FC_ERR_NO_MEMORY;
    }
    r->fd = open(path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (r->fd < 0 || fstat(r->fd, &st) != 0) {
        int e = errno;
        fc_file_error(err, errlen, path, e, "cannot open");
        fc_exr_close(r);
        return e == ENOENT ? FC_ERR_IO : fc_result_from_errno(e);
    }
    r->file_size = (int64_t)st.st_size;

    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = fc_exr_capture_error;
    init.user_data = r;
    init.read_fn = read_fn;
    init.size_fn = size_fn;
    /* A truncated or damaged file is an error, not a partially reconstructed image. */
    init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
    fc_exr_capture_to(&r->sink);
    exr_result_t rc = exr_start_read(&r->ctx, path, &init);
    fc_exr_capture_to(NULL);
    if (rc != EXR_ERR_SUCCESS) {
        fc_file_error(err, errlen, path, 0, "not a readable OpenEXR file: %s", fc_exr_reason(&r->sink, rc));
        fc_exr_close(r);
        return rc == EXR_ERR_OUT_OF_MEMORY ? FC_ERR_NO_MEMORY : FC_ERR_FORMAT;
    }
    fc_exr_capture_to(&r->sink);
    fc_result frc = load_header(r, err, errlen);
    fc_exr_capture_to(NULL);
    if (frc != FC_OK) {
        fc_exr_close(r);
        return frc;
    }
    *out = r;
    return FC_OK;
}

void fc_exr_close(fc_exr_reader *r)
{
    if (!r) {
        return;
    }
    if (r->ctx) {
        exr_finish(&r->ctx);
    }
    if (r->fd >= 0) {
        close(r->fd);
    }
    for (size_t i = 0; i < r->owned_count; i++) {
        free(r->owned[i]);
    }
    free(r->owned);
    free(r->attrs);
    free(r->path);
    free(r);
}

int32_t fc_exr_width(const fc_exr_reader *r)
{
    return r->width;
}
int32_t fc_exr_height(const fc_exr_reader *r)
{
    return r->height;
}
fc_exr_compression fc_exr_compression_of(const fc_exr_reader *r)
{
    return r->compression;
}
size_t fc_exr_channel_count(const fc_exr_reader *r)
{
    return (size_t)r->chlist->num_channels;
}

static fc_exr_type type_of(exr_pixel_type_t t)
{
    return t == EXR_PIXEL_UINT ? FC_EXR_UINT : t == EXR_PIXEL_HALF ? FC_EXR_HALF : FC_EXR_FLOAT;
}

fc_result fc_exr_channel_at(const fc_exr_reader *r, size_t index, const char **name, fc_exr_type *type)
{
    if (index >= fc_exr_channel_count(r)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *name = r->chlist->entries[index].name.str;
    *type = type_of(r->chlist->entries[index].pixel_type);
    return FC_OK;
}

size_t fc_exr_attr_count(const fc_exr_reader *r)
{
    return r->attr_count;
}

fc_result fc_exr_attr_at(const fc_exr_reader *r, size_t index, fc_exr_attr *out)
{
    if (index >= r->attr_count) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *out = r->attrs[index];
    return FC_OK;
}

static const char *const attr_type_names[] = {
    "string", "int", "double", "v2i", "floatvector", FC_EXR_INT64_VECTOR, FC_EXR_DOUBLE_VECTOR};

fc_result fc_exr_attr_get(const fc_exr_reader *r, const char *name, fc_exr_attr_type type, fc_exr_attr *out, char *err,
                          size_t errlen)
{
    if ((unsigned)type > FC_EXR_ATTR_DOUBLES) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t i = 0; i < r->attr_count; i++) {
        if (strcmp(r->attrs[i].name, name) != 0) {
            continue;
        }
        if (r->attrs[i].type != type) {
            fc_file_error(err, errlen, r->path, 0, "attribute \"%s\" is a %s, expected a %s", name,
                          attr_type_names[r->attrs[i].type], attr_type_names[type]);
            return FC_ERR_FORMAT;
        }
        *out = r->attrs[i];
        return FC_OK;
    }
    fc_file_error(err, errlen, r->path, 0, "attribute \"%s\" (%s) is missing", name, attr_type_names[type]);
    return FC_ERR_FORMAT;
}

/* Match every requested channel to the file's channel list before decoding anything. */
static fc_result check_request(const fc_exr_reader *r, const fc_exr_channel *channels, size_t n, char *err,
                               size_t errlen)
{
    for (size_t i = 0; i < n; i++) {
        const fc_exr_channel *c = &channels[i];
        if (!c->name || !c->data) {
            return FC_ERR_NULL_ARGUMENT;
        }
        int found = -1;
        for (int k = 0; k < r->chlist->num_channels; k++) {
            if (strcmp(r->chlist->entries[k].name.str, c->name) == 0) {
                found = k;
            }
        }
        if (found < 0) {
            fc_file_error(err, errlen, r->path, 0, "channel \"%s\" is missing", c->name);
            return FC_ERR_FORMAT;
        }
        if (type_of(r->chlist->entries[found].pixel_type) != c->type) {
            static const char *const names[] = {"uint", "half", "float"};
            fc_file_error(err, errlen, r->path, 0, "channel \"%s\" is %s, expected %s", c->name,
                          names[type_of(r->chlist->entries[found].pixel_type)], names[c->type]);
            return FC_ERR_FORMAT;
        }
    }
    return FC_OK;
}

static const fc_exr_channel *requested(const fc_exr_channel *channels, size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++) {
        if (strcmp(channels[i].name, name) == 0) {
            return &channels[i];
        }
    }
    return NULL;
}

void fc_exr_tile_size(const fc_exr_reader *r, int32_t *tile_width, int32_t *tile_height)
{
    *tile_width = r->tile_w;
    *tile_height = r->tile_h;
}

/* A rectangle of pixels, relative to the data window's origin. */
typedef struct box {
    int32_t x, y, w, h;
} box;

/* Decoding the chunks that overlap a region into the caller's buffers: a chunk inside the region is decoded in
 * place (the buffers' line stride is the region's width); one that sticks out goes through `scratch` (a chunk's
 * worth per requested channel) and its overlap is copied. */
typedef struct region_read {
    const fc_exr_reader *r;
    const fc_exr_channel *channels;
    size_t channel_count;
    box region;
    exr_decode_pipeline_t dec;
    bool started;
    uint8_t *scratch; /* channel_count × chunk_pixels × 4 bytes */
    size_t chunk_pixels;
} region_read;

static exr_result_t decode_chunk(region_read *rr, const exr_chunk_info_t *cinfo, box chunk)
{
    const fc_exr_reader *r = rr->r;
    exr_result_t rc = rr->started ? exr_decoding_update(r->ctx, 0, cinfo, &rr->dec)
                                  : exr_decoding_initialize(r->ctx, 0, cinfo, &rr->dec);
    if (rc != EXR_ERR_SUCCESS) {
        return rc;
    }
    box g = rr->region;
    bool inside = chunk.x >= g.x && chunk.y >= g.y && chunk.x + chunk.w <= g.x + g.w && chunk.y + chunk.h <= g.y + g.h;
    for (int16_t c = 0; c < rr->dec.channel_count; c++) {
        exr_coding_channel_info_t *ch = &rr->dec.channels[c];
        const fc_exr_channel *dst = requested(rr->channels, rr->channel_count, ch->channel_name);
        if (!dst) {
            ch->decode_to_ptr = NULL; /* not requested: skipped */
            continue;
        }
        ch->user_bytes_per_element = 4;
        ch->user_data_type = (uint16_t)(dst->type == FC_EXR_UINT ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT);
        ch->user_pixel_stride = 4;
        if (inside) {
            ch->user_line_stride = (int32_t)((size_t)g.w * 4);
            ch->decode_to_ptr =
                (uint8_t *)dst->data + ((size_t)(chunk.y - g.y) * (size_t)g.w + (size_t)(chunk.x - g.x)) * 4;
        } else {
            ch->user_line_stride = (int32_t)((size_t)chunk.w * 4);
            ch->decode_to_ptr = rr->scratch + (size_t)(dst - rr->channels) * rr->chunk_pixels * 4;
        }
    }
    if (!rr->started) {
        rc = exr_decoding_choose_default_routines(r->ctx, 0, &rr->dec);
        rr->started = true;
    }
    if (rc == EXR_ERR_SUCCESS) {
        rc = exr_decoding_run(r->ctx, 0, &rr->dec);
    }
    if (rc != EXR_ERR_SUCCESS || inside) {
        return rc;
    }
    int32_t x0 = chunk.x > g.x ? chunk.x : g.x, x1 = chunk.x + chunk.w < g.x + g.w ? chunk.x + chunk.w : g.x + g.w;
    int32_t y0 = chunk.y > g.y ? chunk.y : g.y, y1 = chunk.y + chunk.h < g.y + g.h ? chunk.y + chunk.h : g.y + g.h;
    for (size_t c = 0; c < rr->channel_count; c++) {
        const uint8_t *src = rr->scratch + c * rr->chunk_pixels * 4;
        for (int32_t y = y0; y < y1; y++) {
            memcpy((uint8_t *)rr->channels[c].data + ((size_t)(y - g.y) * (size_t)g.w + (size_t)(x0 - g.x)) * 4,
                   src + ((size_t)(y - chunk.y) * (size_t)chunk.w + (size_t)(x0 - chunk.x)) * 4, (size_t)(x1 - x0) * 4);
        }
    }
    return EXR_ERR_SUCCESS;
}

fc_result fc_exr_read_region(const fc_exr_reader *r, int32_t x, int32_t y, int32_t width, int32_t height,
                             const fc_exr_channel *channels, size_t channel_count, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!r || (!channels && channel_count)) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (x < 0 || y < 0 || width <= 0 || height <= 0 || width > r->width - x || height > r->height - y) {
        fc_file_error(err, errlen, r->path, 0, "region %dx%d at (%d, %d) is not inside the %dx%d image", (int)width,
                      (int)height, (int)x, (int)y, (int)r->width, (int)r->height);
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_result frc = check_request(r, channels, channel_count, err, errlen);
    if (frc != FC_OK) {
        return frc;
    }
    region_read rr = {.r = r,
                      .channels = channels,
                      .channel_count = channel_count,
                      .region = {x, y, width, height},
                      .dec = EXR_DECODE_PIPELINE_INITIALIZER};
    fc_exr_errsink sink;
    fc_exr_capture_to(&sink);
    int32_t lines = 0;
    exr_result_t rc = r->tile_w ? EXR_ERR_SUCCESS : exr_get_scanlines_per_chunk(r->ctx, 0, &lines);
    int32_t step_x = r->tile_w ? r->tile_w : r->width, step_y = r->tile_w ? r->tile_h : lines;
    rr.chunk_pixels = (size_t)step_x * (size_t)(step_y > 0 ? step_y : 1);
    rr.scratch = malloc(channel_count * rr.chunk_pixels * 4 + 4);
    if (!rr.scratch) {
        fc_exr_capture_to(NULL);
        return FC_ERR_NO_MEMORY;
    }
    int32_t cx = x / step_x, cy = y / (step_y > 0 ? step_y : 1), fail_y = y;
    for (int32_t ty = cy; rc == EXR_ERR_SUCCESS && ty * step_y < y + height; ty++) {
        for (int32_t tx = r->tile_w ? cx : 0; rc == EXR_ERR_SUCCESS && tx * step_x < x + width; tx++) {
            exr_chunk_info_t cinfo;
            fail_y = ty * step_y;
            rc = r->tile_w ? exr_read_tile_chunk_info(r->ctx, 0, tx, ty, 0, 0, &cinfo)
                           : exr_read_scanline_chunk_info(r->ctx, 0, r->y0 + ty * step_y, &cinfo);
            if (rc == EXR_ERR_SUCCESS) {
                box chunk = {tx * step_x, ty * step_y, cinfo.width, cinfo.height};
                rc = decode_chunk(&rr, &cinfo, chunk);
            }
        }
    }
    if (rr.started) {
        exr_decoding_destroy(r->ctx, &rr.dec);
    }
    free(rr.scratch);
    fc_exr_capture_to(NULL);
    if (rc != EXR_ERR_SUCCESS) {
        fc_file_error(err, errlen, r->path, 0, "pixel data unreadable at scanline %d (truncated or corrupt file): %s",
                      (int)fail_y, fc_exr_reason(&sink, rc));
        return rc == EXR_ERR_OUT_OF_MEMORY ? FC_ERR_NO_MEMORY : FC_ERR_FORMAT;
    }
    return FC_OK;
}

fc_result fc_exr_read(const fc_exr_reader *r, const fc_exr_channel *channels, size_t channel_count, char *err,
                      size_t errlen)
{
    return fc_exr_read_region(r, 0, 0, r->width, r->height, channels, channel_count, err, errlen);
}
