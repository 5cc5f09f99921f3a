/* flash_file: the simulated configuration flash (NOR: erase → 0xFF, program clears bits), persisted atomically to a
 * file, with a power cut at a chosen programmed byte or during an erase.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_FLASH_FILE_H
#define FCSIM_FLASH_FILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/** Result of flash operations (0 ok; the cut is not an error of the flash, it is the end of power). */
enum flash_file_rc { FLASH_FILE_OK = 0, FLASH_FILE_ERANGE = -1, FLASH_FILE_EIO = -2, FLASH_FILE_CUT = 1 };

/** Flash of `slots` slots of `slot_size` bytes, optionally backed by a file. */
struct flash_file {
    uint8_t *mem;
    uint32_t slot_size;
    uint32_t slots;
    char *path;              /**< NULL: RAM only */
    bool dirty;              /**< changed since the last flash_persist */
    int64_t cut_after_bytes; /**< >= 0: power is cut when this many more bytes have been programmed */
    int64_t cut_at_erase;    /**< >= 1: power is cut during the n-th erase from now (slot left half erased) */
    uint64_t erases, programmed, overwrites; /**< statistics; overwrites = programs of non-erased bytes */
};

/** Allocate and load from `path` (NULL: RAM only). A missing file is created erased; an existing file must be exactly
 *  slots*slot_size bytes (else FLASH_FILE_ERANGE). Returns FLASH_FILE_OK, ERANGE, or EIO (errno set). */
int flash_file_open(struct flash_file *f, const char *path, uint32_t slots, uint32_t slot_size);

/** Write a dirty image to the file atomically (temp file, fsync, rename, fsync of the directory). */
int flash_file_persist(struct flash_file *f);

/** Free memory (persists first if dirty; returns that result). */
int flash_file_close(struct flash_file *f);

/** Erase `slot` to 0xFF. FLASH_FILE_CUT: power failed during it (first half erased, second half untouched). */
int flash_file_erase(struct flash_file *f, uint32_t slot);

/** Program: mem &= data for `len` bytes at `offset` of `slot`. FLASH_FILE_CUT: power failed after the armed byte
 *  count; only bytes before it are written. */
int flash_file_program(struct flash_file *f, uint32_t slot, uint32_t offset, const uint8_t *data, uint32_t len);

/** Read `len` bytes. */
int flash_file_read(const struct flash_file *f, uint32_t slot, uint32_t offset, uint8_t *buf, uint32_t len);

#endif
