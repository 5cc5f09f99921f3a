/* SPDX-License-Identifier: MIT */
/* Atomic file replacement (temporary file, fsync, rename, folder fsync) for every file the data set writes. */
#define _POSIX_C_SOURCE 200809L
#include "exr/atomic_file.h"
#include "errmsg.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "filtercam/exr.h"

static atomic_uint g_tmp_counter;
static fc_exr_write_fault_fn g_fault_fn;
static void *g_fault_user;

void fc_exr_set_write_fault(fc_exr_write_fault_fn fn, void *user)
{
    g_fault_fn = fn;
    g_fault_user = user;
}

void fc_file_error(char *err, size_t errlen, const char *path, int e, const char *fmt, ...)
{
    if (!err || errlen == 0) {
        return;
    }
    int n = snprintf(err, errlen, "%s: ", path ? path : "(no file)");
    if (n < 0 || (size_t)n >= errlen) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    int m = vsnprintf(err + n, errlen - (size_t)n, fmt, ap);
    va_end(ap);
    if (e != 0 && m >= 0 && (size_t)(n + m) < errlen) {
        snprintf(err + n + m, errlen - (size_t)(n + m), ": %s", strerror(e));
    }
}

/* The folder holding `path` ("." for a bare name), newly allocated. */
static char *folder_of(const char *path)
{
    char *copy = strdup(path);
    if (!copy) {
        return NULL;
    }
    char *dir = strdup(dirname(copy));
    free(copy);
    return dir;
}

static fc_result fsync_folder(const char *path, char *err, size_t errlen)
{
    char *dir = folder_of(path);
    if (!dir) {
        return FC_ERR_NO_MEMORY;
    }
    fc_result rc = FC_OK;
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    /* EINVAL: a file system that cannot sync folders (the rename is then as durable as it can be made). */
    if (fd < 0 || (fsync(fd) != 0 && errno != EINVAL)) {
        int e = errno;
        fc_file_error(err, errlen, dir, e, "cannot sync the folder");
        rc = fc_result_from_errno(e);
    }
    if (fd >= 0) {
        close(fd);
    }
    free(dir);
    return rc;
}

fc_result fc_atomic_open(fc_atomic_file *f, const char *path, char *err, size_t errlen)
{
    f->fd = -1;
    f->path = strdup(path);
    char *dir = folder_of(path);
    const char *base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    size_t len = (dir ? strlen(dir) : 0) + strlen(base) + 48;
    f->tmp_path = malloc(len);
    if (!f->path || !dir || !f->tmp_path) {
        free(dir);
        fc_atomic_discard(f);
        return FC_ERR_NO_MEMORY;
    }
    /* A hidden name in the same folder (rename() is atomic only within one file system, and readers skip it),
     * unique per process and call; created with mode 0666 so that the umask applies as for any new file. */
    do {
        snprintf(f->tmp_path, len, "%s/.%s.%ld.%u.tmp", dir, base, (long)getpid(),
                 atomic_fetch_add(&g_tmp_counter, 1u));
        f->fd = open(f->tmp_path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    } while (f->fd < 0 && errno == EEXIST);
    free(dir);
    if (f->fd < 0) {
        int e = errno;
        fc_file_error(err, errlen, path, e, "cannot create a temporary file next to it");
        free(f->tmp_path);
        f->tmp_path = NULL; /* nothing to remove */
        fc_atomic_discard(f);
        return fc_result_from_errno(e);
    }
    return FC_OK;
}

fc_result fc_atomic_pwrite(fc_atomic_file *f, const void *buf, uint64_t size, uint64_t offset, char *err, size_t errlen)
{
    const uint8_t *p = buf;
    while (size > 0) {
        int injected = g_fault_fn ? g_fault_fn(g_fault_user, offset, size) : 0;
        ssize_t n = injected ? -1 : pwrite(f->fd, p, size, (off_t)offset);
        if (n < 0) {
            int e = injected ? injected : errno;
            if (e == EINTR) {
                continue;
            }
            fc_file_error(err, errlen, f->path, e, "write failed");
            return fc_result_from_errno(e);
        }
        p += n;
        offset += (uint64_t)n;
        size -= (uint64_t)n;
    }
    return FC_OK;
}

fc_result fc_atomic_commit(fc_atomic_file *f, char *err, size_t errlen)
{
    if (fsync(f->fd) != 0 || close(f->fd) != 0) {
        int e = errno;
        f->fd = -1;
        fc_file_error(err, errlen, f->path, e, "cannot flush the file to disk");
        fc_atomic_discard(f);
        return fc_result_from_errno(e);
    }
    f->fd = -1;
    if (rename(f->tmp_path, f->path) != 0) {
        int e = errno;
        fc_file_error(err, errlen, f->path, e, "cannot rename the temporary file %s over it", f->tmp_path);
        fc_atomic_discard(f);
        return fc_result_from_errno(e);
    }
    free(f->tmp_path);
    f->tmp_path = NULL;
    fc_result rc = fsync_folder(f->path, err, errlen);
    fc_atomic_discard(f);
    return rc;
}

void fc_atomic_discard(fc_atomic_file *f)
{
    if (f->fd >= 0) {
        close(f->fd);
    }
    f->fd = -1;
    if (f->tmp_path) {
        unlink(f->tmp_path);
    }
    free(f->tmp_path);
    free(f->path);
    f->tmp_path = NULL;
    f->path = NULL;
}
