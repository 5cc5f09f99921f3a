/* byte_fifo: a fixed-capacity byte ring, the simulated USB endpoint buffers.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_BYTE_FIFO_H
#define FCSIM_BYTE_FIFO_H

#include <stddef.h>
#include <stdint.h>

#define BYTE_FIFO_CAP 4096u

/** Ring of at most BYTE_FIFO_CAP bytes. */
struct byte_fifo {
    uint8_t buf[BYTE_FIFO_CAP];
    size_t head; /**< index of the oldest byte */
    size_t n;    /**< bytes held */
};

/** Empty it. */
void byte_fifo_clear(struct byte_fifo *f);

/** Free space in bytes. */
size_t byte_fifo_space(const struct byte_fifo *f);

/** Append up to n bytes; returns how many fitted. */
size_t byte_fifo_put(struct byte_fifo *f, const uint8_t *data, size_t n);

/** Copy up to n of the oldest bytes to out without removing them; returns the count. */
size_t byte_fifo_peek(const struct byte_fifo *f, uint8_t *out, size_t n);

/** Remove up to n of the oldest bytes; returns the count. */
size_t byte_fifo_drop(struct byte_fifo *f, size_t n);

#endif
