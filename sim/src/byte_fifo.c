/* byte_fifo: ring buffer with put / peek / drop.
 * SPDX-License-Identifier: MIT */
#include "byte_fifo.h"

#include <string.h>

void byte_fifo_clear(struct byte_fifo *f)
{
    f->head = 0;
    f->n = 0;
}

size_t byte_fifo_space(const struct byte_fifo *f)
{
    return BYTE_FIFO_CAP - f->n;
}

size_t byte_fifo_put(struct byte_fifo *f, const uint8_t *data, size_t n)
{
    if (n > byte_fifo_space(f)) {
        n = byte_fifo_space(f);
    }
    if (n == 0) {
        return 0;
    }
    size_t tail = (f->head + f->n) % BYTE_FIFO_CAP;
    size_t first = BYTE_FIFO_CAP - tail < n ? BYTE_FIFO_CAP - tail : n;
    memcpy(f->buf + tail, data, first);
    memcpy(f->buf, data + first, n - first);
    f->n += n;
    return n;
}

size_t byte_fifo_peek(const struct byte_fifo *f, uint8_t *out, size_t n)
{
    if (n > f->n) {
        n = f->n;
    }
    if (n == 0) {
        return 0;
    }
    size_t first = BYTE_FIFO_CAP - f->head < n ? BYTE_FIFO_CAP - f->head : n;
    memcpy(out, f->buf + f->head, first);
    memcpy(out + first, f->buf, n - first);
    return n;
}

size_t byte_fifo_drop(struct byte_fifo *f, size_t n)
{
    if (n > f->n) {
        n = f->n;
    }
    f->head = (f->head + n) % BYTE_FIFO_CAP;
    f->n -= n;
    return n;
}
