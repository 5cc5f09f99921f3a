/* OpenEXR images for the data set, raw frames and light fields: scanline or tiled files with any number of named
 * channels from caller-owned planar buffers, typed header attributes, atomic writes and validated reads.
 * SPDX-License-Identifier: MIT
 *
 * Built on the OpenEXR C library (OpenEXRCore, openexr.h). Files are single-part images (scanline; or tiled, one
 * level, from fc_exr_tiles_*) whose data window
 * and display window are (0,0)-(width-1,height-1). Every buffer is planar, row-major, width*height elements:
 * uint32_t for FC_EXR_UINT, float for FC_EXR_HALF and FC_EXR_FLOAT (half channels are converted on write and
 * read). A write goes to a temporary file in the destination's folder, is fsynced and renamed over the
 * destination, and the folder is fsynced: after a crash the destination holds the old file or the complete new one,
 * and after a failed write (full disk, I/O error) no partial file is left. Before the rename the file is read back
 * and compared with the buffers (OpenEXRCore 3.1 can damage a chunk that does not compress; such an image is
 * written again uncompressed). Errors: fc_result, and a message
 * "FILE: reason" in the caller's err buffer (err may be NULL when errlen is 0).
 */
#ifndef FILTERCAM_EXR_H
#define FILTERCAM_EXR_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Pixel type of a channel as stored in the file. */
typedef enum fc_exr_type {
    FC_EXR_UINT = 0,  /**< 32-bit unsigned integer (buffer: uint32_t) */
    FC_EXR_HALF = 1,  /**< 16-bit float (buffer: float, rounded to nearest half on write) */
    FC_EXR_FLOAT = 2, /**< 32-bit float (buffer: float) */
} fc_exr_type;

/** Lossless compressions (the lossy ones of OpenEXR are not offered: the data set holds measurements). */
typedef enum fc_exr_compression {
    FC_EXR_ZIP = 0,  /**< zlib, 16 scanlines per block (the default) */
    FC_EXR_NONE = 1, /**< uncompressed */
    FC_EXR_RLE = 2,  /**< run-length */
    FC_EXR_ZIPS = 3, /**< zlib, one scanline per block */
    FC_EXR_PIZ = 4,  /**< wavelet + Huffman, 32 scanlines per block */
} fc_exr_compression;

/** One channel: its name, stored type and planar buffer (read: filled; write: only read). */
typedef struct fc_exr_channel {
    const char *name;
    fc_exr_type type;
    void *data;
} fc_exr_channel;

/** Header attribute types. Standard OpenEXR types except the two vectors of 64-bit values, which are stored as
 * user-typed attributes ("int64Vector", "doubleVector": little-endian values, count = size / 8) that every
 * OpenEXR reader preserves and lists. */
typedef enum fc_exr_attr_type {
    FC_EXR_ATTR_STRING = 0,  /**< "string" */
    FC_EXR_ATTR_INT = 1,     /**< "int" (int32) */
    FC_EXR_ATTR_DOUBLE = 2,  /**< "double" */
    FC_EXR_ATTR_V2I = 3,     /**< "v2i": two int32 (e.g. a grid position m, n) */
    FC_EXR_ATTR_FLOATS = 4,  /**< "floatvector" */
    FC_EXR_ATTR_INT64S = 5,  /**< "int64Vector" (e.g. timestamps in ns) */
    FC_EXR_ATTR_DOUBLES = 6, /**< "doubleVector" (e.g. exposure times in s, geometry) */
} fc_exr_attr_type;

/** A typed attribute. For vectors `count` is the number of elements; for V2I it is 2, for scalars 1. On read the
 * pointers point into the reader and stay valid until fc_exr_close(). */
typedef struct fc_exr_attr {
    const char *name;
    fc_exr_attr_type type;
    int32_t count;
    union {
        const char *s;
        int32_t i;
        double d;
        int32_t v2i[2];
        const float *floats;
        const int64_t *int64s;
        const double *doubles;
    } value;
} fc_exr_attr;

/** An image to write. Channel names must be distinct and non-empty; attribute names must be distinct and not one
 * the library manages (the required channels, compression, dataWindow, displayWindow, lineOrder, pixelAspectRatio,
 * screenWindowCenter, screenWindowWidth, and the structural type, name, version, chunkCount, tiles). */
typedef struct fc_exr_image {
    int32_t width, height;
    fc_exr_compression compression;
    const fc_exr_channel *channels;
    size_t channel_count;
    const fc_exr_attr *attrs;
    size_t attr_count;
} fc_exr_image;

/** Write `img` to `path` atomically (see the top of this file). FC_ERR_NO_SPACE on a full disk,
 * FC_ERR_ACCESS when the folder is not writable, FC_ERR_IO for other write failures, FC_ERR_INVALID_ARGUMENT for
 * a malformed image description. */
FC_API fc_result fc_exr_write(const char *path, const fc_exr_image *img, char *err, size_t errlen);

/** An image written row by row, for images too large to hold at once (the light field of a long scan). Begin with
 * the image description (channel buffers unused, may be NULL), hand in its rows top to bottom in any batches,
 * commit after the last; discard (or a failed commit) removes the temporary file. Atomic like fc_exr_write():
 * nothing appears at `path` before the commit. Always uncompressed (FC_EXR_NONE is required): fc_exr_write()'s
 * read-back of every pixel would need the whole image, and OpenEXRCore's damaged incompressible chunks (see
 * above) only occur with compression; the commit reads the header and the line offset table back. */
typedef struct fc_exr_row_writer fc_exr_row_writer;

FC_API fc_result fc_exr_rows_begin(const char *path, const fc_exr_image *img, fc_exr_row_writer **out, char *err,
                                   size_t errlen);
/** `count` more rows: rows[c] holds count × width elements of channel c (in the order of the image description),
 * row-major. FC_ERR_STATE when they do not fit or an earlier call failed; FC_ERR_NO_SPACE / FC_ERR_IO from the disk. */
FC_API fc_result fc_exr_rows_write(fc_exr_row_writer *w, const void *const *rows, int32_t count, char *err,
                                   size_t errlen);
/** Finish (offset table), check, fsync and rename into place; frees w whatever the result. FC_ERR_STATE if rows are
 * missing (nothing is written then). */
FC_API fc_result fc_exr_rows_commit(fc_exr_row_writer *w, char *err, size_t errlen);
/** Abandon the file (NULL is fine). */
FC_API void fc_exr_rows_discard(fc_exr_row_writer *w);

/** An image written tile by tile, for images too large to hold even one full row of (the light field of a scan with
 * many positions: one tile per sensor image). A tiled OpenEXR part of one level (ONE_LEVEL, ROUND_DOWN) whose
 * tiles are tile_width × tile_height pixels (those of the last column / row cut at the image's edge); line order
 * RANDOM_Y, so the tiles may be handed in in any order, each exactly once. Begin, write, commit, discard and the
 * atomic file as for the row writer; always uncompressed (FC_EXR_NONE required). */
typedef struct fc_exr_tile_writer fc_exr_tile_writer;

FC_API fc_result fc_exr_tiles_begin(const char *path, const fc_exr_image *img, int32_t tile_width, int32_t tile_height,
                                    fc_exr_tile_writer **out, char *err, size_t errlen);
/** Tile (tx, ty) — pixels x in [tx·tile_width, …), y in [ty·tile_height, …) — from planes[c] (channel c of the
 * image description), row-major, as many columns per row as the tile has (tile_width, less at the right edge).
 * FC_ERR_INVALID_ARGUMENT for a tile outside the image, FC_ERR_STATE for one already written or after an earlier
 * failure; FC_ERR_NO_SPACE / FC_ERR_IO from the disk. */
FC_API fc_result fc_exr_tiles_write(fc_exr_tile_writer *w, int32_t tx, int32_t ty, const void *const *planes, char *err,
                                    size_t errlen);
/** Finish, check, fsync and rename into place; frees w whatever the result. FC_ERR_STATE if tiles are missing. */
FC_API fc_result fc_exr_tiles_commit(fc_exr_tile_writer *w, char *err, size_t errlen);
/** Abandon the file (NULL is fine). */
FC_API void fc_exr_tiles_discard(fc_exr_tile_writer *w);

/** An open file being read. */
typedef struct fc_exr_reader fc_exr_reader;

/** Open `path` and parse its header. FC_ERR_FORMAT for a file that is not a complete single-part scanline or
 * one-level tiled OpenEXR image (truncated, corrupt, mipmapped, deep, multi-part), FC_ERR_IO / FC_ERR_ACCESS when
 * it cannot be read. */
FC_API fc_result fc_exr_open(const char *path, fc_exr_reader **out, char *err, size_t errlen);
FC_API void fc_exr_close(fc_exr_reader *r);

FC_API int32_t fc_exr_width(const fc_exr_reader *r);
FC_API int32_t fc_exr_height(const fc_exr_reader *r);
FC_API fc_exr_compression fc_exr_compression_of(const fc_exr_reader *r);
/** Channels in the file's (alphabetical) order: name and stored type; index < fc_exr_channel_count(). */
FC_API size_t fc_exr_channel_count(const fc_exr_reader *r);
FC_API fc_result fc_exr_channel_at(const fc_exr_reader *r, size_t index, const char **name, fc_exr_type *type);

/** The free attributes (not managed by the library) of the types above, in the file's order, and their count.
 * Attributes of other types (chromaticities, matrices, ...) are not listed. */
FC_API size_t fc_exr_attr_count(const fc_exr_reader *r);
FC_API fc_result fc_exr_attr_at(const fc_exr_reader *r, size_t index, fc_exr_attr *out);
/** The attribute `name`, which must have type `type`: FC_ERR_FORMAT (message naming the attribute) when it is
 * missing or of another type. */
FC_API fc_result fc_exr_attr_get(const fc_exr_reader *r, const char *name, fc_exr_attr_type type, fc_exr_attr *out,
                                 char *err, size_t errlen);

/** Read the named channels into the caller's buffers (width*height elements each, typed by channels[i].type,
 * which must equal the stored type). FC_ERR_FORMAT, with a message naming the channel, when a channel is missing
 * or has another type, and when the pixel data is truncated or corrupt. */
FC_API fc_result fc_exr_read(const fc_exr_reader *r, const fc_exr_channel *channels, size_t channel_count, char *err,
                             size_t errlen);

/** The tile size of a tiled file (0 × 0 for a scanline file). */
FC_API void fc_exr_tile_size(const fc_exr_reader *r, int32_t *tile_width, int32_t *tile_height);

/** Read the region x in [x, x + width), y in [y, y + height) of the named channels into the caller's buffers
 * (width*height elements each, row-major; types as for fc_exr_read, which reads the whole image this way). Only
 * the chunks (tiles or scanline blocks) that overlap the region are decoded. FC_ERR_INVALID_ARGUMENT for a region
 * not inside the image. */
FC_API fc_result fc_exr_read_region(const fc_exr_reader *r, int32_t x, int32_t y, int32_t width, int32_t height,
                                    const fc_exr_channel *channels, size_t channel_count, char *err, size_t errlen);

/** Test hook: when set, called before every write to a temporary file with the bytes about to be written; a
 * non-zero return is taken as that errno (e.g. ENOSPC) and fails the write. NULL (the default) disables it. */
typedef int (*fc_exr_write_fault_fn)(void *user, uint64_t offset, uint64_t size);
FC_API void fc_exr_set_write_fault(fc_exr_write_fault_fn fn, void *user);

#ifdef __cplusplus
}
#endif
#endif
