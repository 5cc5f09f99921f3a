/* Internal: explicit little-endian readers/writers named after the C type, for the X-macro pack/unpack code.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_SRC_WIRE_H
#define FCPROTO_SRC_WIRE_H

#include <stddef.h>
#include <stdint.h>

static inline uint64_t fcp_rd_le(const uint8_t *p, unsigned n)
{
    uint64_t v = 0;
    for (unsigned i = n; i-- > 0;) {
        v = (v << 8) | p[i];
    }
    return v;
}

static inline void fcp_wr_le(uint8_t *p, unsigned n, uint64_t v)
{
    for (unsigned i = 0; i < n; i++) {
        p[i] = (uint8_t)(v & 0xFFu);
        v >>= 8;
    }
}

/* Sign-extend the low n bytes of v. */
static inline int64_t fcp_sext(uint64_t v, unsigned n)
{
    if (n >= 8) {
        return (int64_t)v;
    }
    uint64_t sign = (uint64_t)1 << (8u * n - 1u);
    v &= (sign << 1) - 1u;
    return (int64_t)(v ^ sign) - (int64_t)sign;
}

#define FCP_WIRE_RW(T, N, SIGNED)                                                                                      \
    static inline size_t fcp_wr_##T(uint8_t *p, size_t o, T v)                                                         \
    {                                                                                                                  \
        fcp_wr_le(p + o, N, (uint64_t)v);                                                                              \
        return o + N;                                                                                                  \
    }                                                                                                                  \
    static inline size_t fcp_rd_##T(const uint8_t *p, size_t o, T *v)                                                  \
    {                                                                                                                  \
        *v = SIGNED ? (T)fcp_sext(fcp_rd_le(p + o, N), N) : (T)fcp_rd_le(p + o, N);                                    \
        return o + N;                                                                                                  \
    }

FCP_WIRE_RW(uint8_t, 1u, 0)
FCP_WIRE_RW(int8_t, 1u, 1)
FCP_WIRE_RW(uint16_t, 2u, 0)
FCP_WIRE_RW(int16_t, 2u, 1)
FCP_WIRE_RW(uint32_t, 4u, 0)
FCP_WIRE_RW(int32_t, 4u, 1)
FCP_WIRE_RW(uint64_t, 8u, 0)

#undef FCP_WIRE_RW

#endif
