/* CRC-32/ISO-HDLC: the catalogue check value, chaining, and agreement with an independent bitwise implementation.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fcproto/crc.h"

/* Straight from the definition: reflected input/output, poly 0x04C11DB7 reflected = 0xEDB88320. */
static uint32_t crc_bitwise(const uint8_t *d, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= d[i];
        for (int b = 0; b < 8; b++) {
            c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
        }
    }
    return c ^ 0xFFFFFFFFu;
}

int main(void)
{
    const uint8_t *check = (const uint8_t *)"123456789";
    EXPECT_EQ(fcp_crc32(check, 9), 0xCBF43926u);
    EXPECT_EQ(fcp_crc32(check, 9), FCP_CRC32_CHECK);
    EXPECT_EQ(fcp_crc32(NULL, 0), 0u);
    /* "The quick brown fox jumps over the lazy dog" is a widely published CRC-32 value */
    const char *fox = "The quick brown fox jumps over the lazy dog";
    EXPECT_EQ(fcp_crc32((const uint8_t *)fox, strlen(fox)), 0x414FA339u);
    /* chaining equals one pass */
    EXPECT_EQ(fcp_crc32_update(fcp_crc32(check, 4), check + 4, 5), 0xCBF43926u);
    uint8_t buf[300];
    uint32_t x = 12345u;
    for (size_t i = 0; i < sizeof buf; i++) {
        x = x * 1103515245u + 12345u;
        buf[i] = (uint8_t)(x >> 24);
    }
    for (size_t n = 0; n <= sizeof buf; n += 7) {
        EXPECT_EQ(fcp_crc32(buf, n), crc_bitwise(buf, n));
    }
    TEST_DONE();
}
