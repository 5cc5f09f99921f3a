/* The scan journal: an append-only file of records, each made durable (fdatasync) before the call returns, and
 * replayed on open so that a scan resumes exactly where it stopped.
 * SPDX-License-Identifier: MIT
 *
 * File: the 8-byte magic "FCJRNL1\n", then records [u32 LE payload length][u32 LE CRC-32 (zlib) of the payload]
 * [payload]. A crash can only damage the last record (it is being appended): on open a last record that is
 * incomplete or fails its CRC is cut off (the file is truncated to the last good record and synced) and
 * reported; a damaged record followed by more data is corruption, FC_ERR_FORMAT. The journal is held with an
 * exclusive advisory lock (flock): a second writer gets FC_ERR_BUSY. Errors: fc_result and "FILE: reason" in err.
 */
#ifndef FILTERCAM_JOURNAL_H
#define FILTERCAM_JOURNAL_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest payload of one record. */
#define FC_JOURNAL_MAX_RECORD (1u << 20)

typedef struct fc_journal fc_journal;

/** Open (creating if missing, with its folder fsynced) and replay the journal at `path`. `*torn_bytes` (may be
 * NULL) receives the size of the damaged tail that was cut off (0 normally). */
FC_API fc_result fc_journal_open(const char *path, fc_journal **out, uint64_t *torn_bytes, char *err, size_t errlen);
FC_API void fc_journal_close(fc_journal *j);

/** Records replayed at open plus those appended since. */
FC_API size_t fc_journal_count(const fc_journal *j);
/** Record `index`: its payload (valid until the next append or close) and length. NULL if out of range. */
FC_API const uint8_t *fc_journal_record(const fc_journal *j, size_t index, size_t *len);

/** Append one record and make it durable (write, then fdatasync). On failure nothing of it counts: the file is cut
 * back to its previous length, and FC_ERR_NO_SPACE / FC_ERR_IO is returned. Appends from several threads are
 * serialised; fc_journal_count/fc_journal_record must not run concurrently with an append. */
FC_API fc_result fc_journal_append(fc_journal *j, const void *payload, size_t len, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
