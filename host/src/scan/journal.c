/* SPDX-License-Identifier: MIT */
/* The append-only scan journal: CRC-checked records, fdatasync per append, torn-tail recovery on open. */
#define _DEFAULT_SOURCE /* flock */
#include "filtercam/journal.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "errmsg.h"
#include "exr/atomic_file.h"

static const char MAGIC[8] = {'F', 'C', 'J', 'R', 'N', 'L', '1', '\n'};

struct fc_journal {
    pthread_mutex_t lock; /* appends from several threads (a scan's writer and its sequencer) */
    int fd;
    char *path;
    uint64_t size;   /* bytes of good records (the append offset) */
    uint8_t *data;   /* the whole file's good part, records included */
    size_t *offsets; /* payload offset of each record in data */
    size_t count, cap;
};

static uint32_t crc_of(const uint8_t *p, size_t n)
{
    return (uint32_t)crc32(crc32(0L, Z_NULL, 0), p, (uInt)n);
}

static uint32_t get_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void put_le32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) {
        p[i] = (uint8_t)(v >> (8 * i));
    }
}

static fc_result push_offset(fc_journal *j, size_t off)
{
    if (j->count == j->cap) {
        size_t cap = j->cap ? 2 * j->cap : 64;
        size_t *o = realloc(j->offsets, cap * sizeof *o);
        if (!o) {
            return FC_ERR_NO_MEMORY;
        }
        j->offsets = o;
        j->cap = cap;
    }
    j->offsets[j->count++] = off;
    return FC_OK;
}

static fc_result read_all(fc_journal *j, uint64_t file_size, char *err, size_t errlen)
{
    j->data = malloc(file_size + 1);
    if (!j->data) {
        return FC_ERR_NO_MEMORY;
    }
    uint64_t done = 0;
    while (done < file_size) {
        ssize_t n = pread(j->fd, j->data + done, file_size - done, (off_t)done);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n <= 0) {
            fc_file_error(err, errlen, j->path, n < 0 ? errno : 0, "cannot read the journal");
            return n < 0 ? fc_result_from_errno(errno) : FC_ERR_IO;
        }
        done += (uint64_t)n;
    }
    return FC_OK;
}

/* Replay the records; the good length goes to j->size, a damaged tail is cut off. */
static fc_result replay(fc_journal *j, uint64_t file_size, uint64_t *torn, char *err, size_t errlen)
{
    if (file_size < sizeof MAGIC || memcmp(j->data, MAGIC, sizeof MAGIC) != 0) {
        fc_file_error(err, errlen, j->path, 0, "not a filtercam scan journal (bad magic)");
        return FC_ERR_FORMAT;
    }
    uint64_t pos = sizeof MAGIC;
    while (pos < file_size) {
        bool whole_header = file_size - pos >= 8;
        uint32_t len = whole_header ? get_le32(j->data + pos) : 0;
        bool fits = whole_header && len <= FC_JOURNAL_MAX_RECORD && len <= file_size - pos - 8;
        if (fits && get_le32(j->data + pos + 4) == crc_of(j->data + pos + 8, len)) {
            fc_result rc = push_offset(j, (size_t)pos + 8);
            if (rc != FC_OK) {
                return rc;
            }
            pos += 8 + (uint64_t)len;
            continue;
        }
        /* A damaged record: the torn end of an interrupted append only if nothing follows it. */
        if (fits && pos + 8 + len < file_size) {
            fc_file_error(err, errlen, j->path, 0,
                          "record %zu at byte %llu is damaged and followed by more data "
                          "(corrupt journal, not an interrupted write)",
                          j->count, (unsigned long long)pos);
            return FC_ERR_FORMAT;
        }
        break;
    }
    *torn = file_size - pos;
    j->size = pos;
    if (*torn > 0 && (ftruncate(j->fd, (off_t)pos) != 0 || fdatasync(j->fd) != 0)) {
        int e = errno;
        fc_file_error(err, errlen, j->path, e, "cannot cut off the damaged last record");
        return fc_result_from_errno(e);
    }
    return FC_OK;
}

/* A new journal: the magic, synced, and the folder synced so that the file itself survives a crash. */
static fc_result create_new(fc_journal *j, char *err, size_t errlen)
{
    fc_atomic_file f;
    fc_result rc = fc_atomic_open(&f, j->path, err, errlen);
    if (rc == FC_OK) {
        rc = fc_atomic_pwrite(&f, MAGIC, sizeof MAGIC, 0, err, errlen);
    }
    if (rc != FC_OK) {
        fc_atomic_discard(&f);
        return rc;
    }
    return fc_atomic_commit(&f, err, errlen);
}

fc_result fc_journal_open(const char *path, fc_journal **out, uint64_t *torn_bytes, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!path || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    fc_journal *j = calloc(1, sizeof *j);
    if (!j || !(j->path = strdup(path))) {
        free(j);
        return FC_ERR_NO_MEMORY;
    }
    if (pthread_mutex_init(&j->lock, NULL) != 0) {
        free(j->path);
        free(j);
        return FC_ERR_THREAD;
    }
    fc_result rc = FC_OK;
    if (access(path, F_OK) != 0 && errno == ENOENT) {
        rc = create_new(j, err, errlen);
    }
    j->fd = rc == FC_OK ? open(path, O_RDWR | O_CLOEXEC) : -1;
    if (rc == FC_OK && j->fd < 0) {
        int e = errno;
        fc_file_error(err, errlen, path, e, "cannot open the journal");
        rc = fc_result_from_errno(e);
    }
    if (rc == FC_OK && flock(j->fd, LOCK_EX | LOCK_NB) != 0) {
        int e = errno;
        fc_file_error(err, errlen, path, e == EWOULDBLOCK ? 0 : e,
                      e == EWOULDBLOCK ? "another scan is writing this data set (the journal is locked)"
                                       : "cannot lock the journal");
        rc = e == EWOULDBLOCK ? FC_ERR_BUSY : fc_result_from_errno(e);
    }
    struct stat st;
    if (rc == FC_OK && fstat(j->fd, &st) != 0) {
        int e = errno;
        fc_file_error(err, errlen, path, e, "cannot stat the journal");
        rc = fc_result_from_errno(e);
    }
    uint64_t torn = 0;
    if (rc == FC_OK) {
        rc = read_all(j, (uint64_t)st.st_size, err, errlen);
    }
    if (rc == FC_OK) {
        rc = replay(j, (uint64_t)st.st_size, &torn, err, errlen);
    }
    if (rc != FC_OK) {
        fc_journal_close(j);
        return rc;
    }
    if (torn_bytes) {
        *torn_bytes = torn;
    }
    *out = j;
    return FC_OK;
}

void fc_journal_close(fc_journal *j)
{
    if (!j) {
        return;
    }
    if (j->fd >= 0) {
        close(j->fd); /* releases the lock */
    }
    free(j->data);
    free(j->offsets);
    free(j->path);
    pthread_mutex_destroy(&j->lock);
    free(j);
}

size_t fc_journal_count(const fc_journal *j)
{
    return j->count;
}

const uint8_t *fc_journal_record(const fc_journal *j, size_t index, size_t *len)
{
    if (index >= j->count) {
        return NULL;
    }
    *len = get_le32(j->data + j->offsets[index] - 8);
    return j->data + j->offsets[index];
}

static fc_result append_locked(fc_journal *j, const void *payload, size_t len, char *err, size_t errlen)
{
    if (err && errlen) {
        err[0] = '\0';
    }
    if (!j || (!payload && len)) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (len > FC_JOURNAL_MAX_RECORD) {
        fc_file_error(err, errlen, j->path, 0, "record of %zu bytes exceeds the limit of %u", len,
                      FC_JOURNAL_MAX_RECORD);
        return FC_ERR_INVALID_ARGUMENT;
    }
    uint8_t *grown = realloc(j->data, j->size + 8 + len + 1);
    if (!grown) {
        return FC_ERR_NO_MEMORY;
    }
    j->data = grown;
    uint8_t *rec = j->data + j->size;
    put_le32(rec, (uint32_t)len);
    memcpy(rec + 8, payload, len);
    put_le32(rec + 4, crc_of(rec + 8, len));
    fc_atomic_file f = {.fd = j->fd, .path = j->path, .tmp_path = NULL};
    fc_result rc = fc_atomic_pwrite(&f, rec, 8 + len, j->size, err, errlen);
    if (rc == FC_OK && fdatasync(j->fd) != 0) {
        int e = errno;
        fc_file_error(err, errlen, j->path, e, "cannot sync the journal");
        rc = fc_result_from_errno(e);
    }
    if (rc != FC_OK) {
        /* nothing of a failed record may count on the next open */
        if (ftruncate(j->fd, (off_t)j->size) == 0) {
            (void)fdatasync(j->fd);
        }
        return rc;
    }
    rc = push_offset(j, (size_t)j->size + 8);
    if (rc != FC_OK) {
        return rc;
    }
    j->size += 8 + len;
    return FC_OK;
}

fc_result fc_journal_append(fc_journal *j, const void *payload, size_t len, char *err, size_t errlen)
{
    if (!j) {
        return FC_ERR_NULL_ARGUMENT;
    }
    pthread_mutex_lock(&j->lock);
    fc_result rc = append_locked(j, payload, len, err, errlen);
    pthread_mutex_unlock(&j->lock);
    return rc;
}
