/* Atomic file replacement: write to a temporary file in the destination's folder, fsync, rename, fsync the folder.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_EXR_ATOMIC_FILE_H
#define FILTERCAM_EXR_ATOMIC_FILE_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

/** A file being written; the destination is untouched until fc_atomic_commit(). */
typedef struct fc_atomic_file {
    int fd;
    char *path;     /* destination */
    char *tmp_path; /* the temporary file next to it */
} fc_atomic_file;

/** Create the temporary file for `path`. */
fc_result fc_atomic_open(fc_atomic_file *f, const char *path, char *err, size_t errlen);
/** Write `size` bytes at `offset` (the whole buffer or an error; the test fault hook of exr.h applies). */
fc_result fc_atomic_pwrite(fc_atomic_file *f, const void *buf, uint64_t size, uint64_t offset, char *err,
                           size_t errlen);
/** fsync, close, rename over the destination, fsync the folder; on failure the temporary file is removed. */
fc_result fc_atomic_commit(fc_atomic_file *f, char *err, size_t errlen);
/** Close and remove the temporary file (after a failure; harmless after a commit). */
void fc_atomic_discard(fc_atomic_file *f);

/** snprintf into err (if errlen > 0) "PATH: what: strerror(e)" or, with e == 0, "PATH: what". */
void fc_file_error(char *err, size_t errlen, const char *path, int e, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

#endif
