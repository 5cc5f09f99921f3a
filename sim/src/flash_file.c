/* flash_file: NOR flash semantics in RAM and an image file replaced atomically, so a crash leaves old or new.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "flash_file.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static size_t total(const struct flash_file *f)
{
    return (size_t)f->slots * f->slot_size;
}

/* read() or write() all n bytes, retrying short transfers and EINTR. */
static int xfer_all(int fd, uint8_t *buf, size_t n, bool writing)
{
    size_t done = 0;
    while (done < n) {
        ssize_t r = writing ? write(fd, buf + done, n - done) : read(fd, buf + done, n - done);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r <= 0) {
            return FLASH_FILE_EIO;
        }
        done += (size_t)r;
    }
    return FLASH_FILE_OK;
}

static int load(struct flash_file *f)
{
    int fd = open(f->path, O_RDONLY | O_CLOEXEC);
    if (fd < 0 && errno == ENOENT) { /* first start: write the erased image now, so a bad path fails at once */
        f->dirty = true;
        return flash_file_persist(f);
    }
    if (fd < 0) {
        return FLASH_FILE_EIO;
    }
    struct stat st;
    int rc = fstat(fd, &st) != 0 ? FLASH_FILE_EIO : FLASH_FILE_OK;
    if (rc == FLASH_FILE_OK && (!S_ISREG(st.st_mode) || (uint64_t)st.st_size != total(f))) {
        rc = FLASH_FILE_ERANGE;
    }
    if (rc == FLASH_FILE_OK) {
        rc = xfer_all(fd, f->mem, total(f), false);
    }
    int saved = errno;
    close(fd);
    errno = saved;
    return rc;
}

int flash_file_open(struct flash_file *f, const char *path, uint32_t slots, uint32_t slot_size)
{
    *f = (struct flash_file){.slot_size = slot_size, .slots = slots, .cut_after_bytes = -1, .cut_at_erase = -1};
    if (slots == 0 || slot_size == 0) {
        return FLASH_FILE_ERANGE;
    }
    f->mem = malloc(total(f));
    if (!f->mem) {
        return FLASH_FILE_EIO;
    }
    memset(f->mem, 0xFF, total(f));
    if (path) {
        f->path = strdup(path);
        int rc = f->path ? load(f) : FLASH_FILE_EIO;
        if (rc != FLASH_FILE_OK) {
            int saved = errno;
            free(f->mem);
            free(f->path);
            *f = (struct flash_file){0};
            errno = saved;
            return rc;
        }
    }
    return FLASH_FILE_OK;
}

static int fsync_dir_of(const char *path)
{
    char *copy = strdup(path);
    if (!copy) {
        return FLASH_FILE_EIO;
    }
    int fd = open(dirname(copy), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    free(copy);
    if (fd < 0) {
        return FLASH_FILE_EIO;
    }
    int rc = fsync(fd) == 0 ? FLASH_FILE_OK : FLASH_FILE_EIO;
    close(fd);
    return rc;
}

int flash_file_persist(struct flash_file *f)
{
    if (!f->path || !f->dirty) {
        return FLASH_FILE_OK;
    }
    size_t n = strlen(f->path) + 16;
    char *tmp = malloc(n);
    if (!tmp) {
        return FLASH_FILE_EIO;
    }
    snprintf(tmp, n, "%s.tmpXXXXXX", f->path);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        free(tmp);
        return FLASH_FILE_EIO;
    }
    int rc = xfer_all(fd, f->mem, total(f), true);
    if (rc == FLASH_FILE_OK && fsync(fd) != 0) {
        rc = FLASH_FILE_EIO;
    }
    if (close(fd) != 0 && rc == FLASH_FILE_OK) {
        rc = FLASH_FILE_EIO;
    }
    if (rc == FLASH_FILE_OK && rename(tmp, f->path) != 0) {
        rc = FLASH_FILE_EIO;
    }
    if (rc != FLASH_FILE_OK) {
        int saved = errno;
        unlink(tmp);
        errno = saved;
    } else {
        rc = fsync_dir_of(f->path);
    }
    free(tmp);
    if (rc == FLASH_FILE_OK) {
        f->dirty = false;
    }
    return rc;
}

int flash_file_close(struct flash_file *f)
{
    int rc = flash_file_persist(f);
    free(f->mem);
    free(f->path);
    *f = (struct flash_file){0};
    return rc;
}

static bool in_range(const struct flash_file *f, uint32_t slot, uint32_t offset, uint32_t len)
{
    return slot < f->slots && offset <= f->slot_size && len <= f->slot_size - offset;
}

int flash_file_erase(struct flash_file *f, uint32_t slot)
{
    if (!in_range(f, slot, 0, f->slot_size)) {
        return FLASH_FILE_ERANGE;
    }
    uint8_t *p = f->mem + (size_t)slot * f->slot_size;
    f->dirty = true;
    f->erases++;
    if (f->cut_at_erase > 0 && --f->cut_at_erase == 0) {
        f->cut_at_erase = -1;
        memset(p, 0xFF, f->slot_size / 2);
        return FLASH_FILE_CUT;
    }
    memset(p, 0xFF, f->slot_size);
    return FLASH_FILE_OK;
}

int flash_file_program(struct flash_file *f, uint32_t slot, uint32_t offset, const uint8_t *data, uint32_t len)
{
    if (!in_range(f, slot, offset, len)) {
        return FLASH_FILE_ERANGE;
    }
    uint8_t *p = f->mem + (size_t)slot * f->slot_size + offset;
    uint32_t n = len;
    bool cut = false;
    if (f->cut_after_bytes >= 0 && (uint64_t)f->cut_after_bytes <= len) {
        n = (uint32_t)f->cut_after_bytes;
        cut = true;
        f->cut_after_bytes = -1;
    } else if (f->cut_after_bytes >= 0) {
        f->cut_after_bytes -= len;
    }
    for (uint32_t i = 0; i < n; i++) {
        if (p[i] != 0xFF) {
            f->overwrites++;
        }
        p[i] &= data[i];
    }
    f->programmed += n;
    if (n > 0) {
        f->dirty = true;
    }
    return cut ? FLASH_FILE_CUT : FLASH_FILE_OK;
}

int flash_file_read(const struct flash_file *f, uint32_t slot, uint32_t offset, uint8_t *buf, uint32_t len)
{
    if (!in_range(f, slot, offset, len)) {
        return FLASH_FILE_ERANGE;
    }
    memcpy(buf, f->mem + (size_t)slot * f->slot_size + offset, len);
    return FLASH_FILE_OK;
}
