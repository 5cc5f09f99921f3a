/* Scan journal: records survive close and reopen; a torn last record (a crash mid-append) is cut off and
 * reported; damage followed by data is corruption; a second writer is refused; a full disk loses nothing.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE /* mkdtemp */
#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../common/check.h"
#include "filtercam/exr.h"
#include "filtercam/journal.h"

static char g_path[300];

static long file_size(void)
{
    struct stat st;
    return stat(g_path, &st) == 0 ? (long)st.st_size : -1;
}

static void append_bytes(const void *p, size_t n)
{
    FILE *f = fopen(g_path, "ab");
    fwrite(p, 1, n, f);
    fclose(f);
}

static int record_is(const fc_journal *j, size_t i, const char *want)
{
    size_t len = 0;
    const uint8_t *p = fc_journal_record(j, i, &len);
    return p && len == strlen(want) && memcmp(p, want, len) == 0;
}

static int fail_all(void *user, uint64_t offset, uint64_t size)
{
    return ENOSPC;
}

enum { THREADS = 4, PER_THREAD = 100 };

static char g_failed; /* its address is an appender's "failed" result */

static void *appender(void *arg)
{
    fc_journal *j = arg;
    char rec[48], err[256];
    for (int i = 0; i < PER_THREAD; i++) {
        int n = snprintf(rec, sizeof rec, "record %d of thread %p", i, (void *)&rec);
        if (fc_journal_append(j, rec, (size_t)n, err, sizeof err) != FC_OK) {
            return &g_failed;
        }
    }
    return NULL;
}

/* Appends from several threads (the scan's writer and its sequencer) never interleave inside a record. */
static void test_concurrent_appends(const char *dir)
{
    char path[300], err[512];
    snprintf(path, sizeof path, "%s/threads.fcj", dir);
    fc_journal *j = NULL;
    EXPECT_EQ(fc_journal_open(path, &j, NULL, err, sizeof err), FC_OK);
    pthread_t t[THREADS];
    for (int i = 0; i < THREADS; i++) {
        EXPECT_EQ(pthread_create(&t[i], NULL, appender, j), 0);
    }
    for (int i = 0; i < THREADS; i++) {
        void *failed = NULL;
        pthread_join(t[i], &failed);
        EXPECT(failed == NULL);
    }
    fc_journal_close(j);
    uint64_t torn = 1;
    EXPECT_EQ(fc_journal_open(path, &j, &torn, err, sizeof err), FC_OK);
    EXPECT_EQ(torn, 0);
    EXPECT_EQ(fc_journal_count(j), THREADS * PER_THREAD);
    fc_journal_close(j);
    unlink(path);
}

int main(void)
{
    char dir[] = "/tmp/fcjournal.XXXXXX", err[512];
    if (!mkdtemp(dir)) {
        return 1;
    }
    snprintf(g_path, sizeof g_path, "%s/journal.fcj", dir);
    fc_journal *j = NULL;
    uint64_t torn = 99;
    EXPECT_EQ(fc_journal_open(g_path, &j, &torn, err, sizeof err), FC_OK);
    EXPECT_EQ(torn, 0);
    EXPECT_EQ(fc_journal_count(j), 0);
    EXPECT_EQ(fc_journal_append(j, "{\"a\":1}", 7, err, sizeof err), FC_OK);
    EXPECT_EQ(fc_journal_append(j, "", 0, err, sizeof err), FC_OK);
    EXPECT_EQ(fc_journal_append(j, "third", 5, err, sizeof err), FC_OK);

    /* one writer only */
    fc_journal *second = NULL;
    EXPECT_EQ(fc_journal_open(g_path, &second, NULL, err, sizeof err), FC_ERR_BUSY);
    EXPECT(strstr(err, "another scan") != NULL);

    /* a full disk: the append fails, the file keeps its length, the record does not count */
    long before = file_size();
    fc_exr_set_write_fault(fail_all, NULL);
    EXPECT_EQ(fc_journal_append(j, "lost", 4, err, sizeof err), FC_ERR_NO_SPACE);
    fc_exr_set_write_fault(NULL, NULL);
    EXPECT(strstr(err, g_path) != NULL);
    EXPECT_EQ(file_size(), before);
    EXPECT_EQ(fc_journal_count(j), 3);
    fc_journal_close(j);

    EXPECT_EQ(fc_journal_open(g_path, &j, &torn, err, sizeof err), FC_OK);
    EXPECT_EQ(fc_journal_count(j), 3);
    EXPECT(record_is(j, 0, "{\"a\":1}") && record_is(j, 1, "") && record_is(j, 2, "third"));
    fc_journal_close(j);

    /* torn tails: a partial header, a header promising more than is there, a full record with a bad CRC */
    const uint8_t partial_header[3] = {5, 0, 0};
    const uint8_t short_payload[10] = {20, 0, 0, 0, 1, 2, 3, 4, 'x', 'y'};
    const uint8_t bad_crc[13] = {5, 0, 0, 0, 0xde, 0xad, 0xbe, 0xef, 'h', 'e', 'l', 'l', 'o'};
    const struct {
        const uint8_t *p;
        size_t n;
    } tails[] = {{partial_header, 3}, {short_payload, 10}, {bad_crc, 13}};
    for (size_t i = 0; i < 3; i++) {
        long good = file_size();
        append_bytes(tails[i].p, tails[i].n);
        EXPECT_EQ(fc_journal_open(g_path, &j, &torn, err, sizeof err), FC_OK);
        EXPECT_EQ(torn, tails[i].n);
        EXPECT_EQ(file_size(), good); /* cut off on disk */
        EXPECT_EQ(fc_journal_count(j), 3);
        EXPECT_EQ(fc_journal_append(j, "after", 5, err, sizeof err), FC_OK); /* and appending continues */
        fc_journal_close(j);
        EXPECT_EQ(fc_journal_open(g_path, &j, &torn, err, sizeof err), FC_OK);
        EXPECT_EQ(fc_journal_count(j), 4);
        EXPECT(record_is(j, 3, "after"));
        fc_journal_close(j);
        /* back to three records for the next case */
        EXPECT_EQ(truncate(g_path, good), 0);
    }

    /* damage in the middle is not a torn write */
    FILE *f = fopen(g_path, "r+b");
    fseek(f, 8 + 8 + 2, SEEK_SET); /* inside the first payload */
    fputc('X', f);
    fclose(f);
    EXPECT_EQ(fc_journal_open(g_path, &j, &torn, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "corrupt journal") != NULL);

    /* not a journal */
    f = fopen(g_path, "wb");
    fputs("{}\n", f);
    fclose(f);
    EXPECT_EQ(fc_journal_open(g_path, &j, &torn, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "bad magic") != NULL);
    unlink(g_path);
    test_concurrent_appends(dir);
    rmdir(dir);
    TEST_DONE();
}
