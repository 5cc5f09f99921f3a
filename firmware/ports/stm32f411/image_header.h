/* The image header at flash offset 0x200 that the host reads (layout and CRC rule: firmware/tools/fcimage.py). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_IMAGE_HEADER_H
#define FC_STM32_IMAGE_HEADER_H

#include <stdint.h>

#define FC_IMAGE_MAGIC       0x4D494346u /* "FCIM" */
#define FC_IMAGE_HDR_VERSION 1u

/* All fields little-endian; image_size and crc32 are filled after linking by fcimage.py stamp. */
struct fc_image_header {
    uint32_t magic;
    uint16_t hdr_version;
    uint16_t hdr_size;
    uint16_t board_id;
    uint16_t reserved;
    uint32_t fw_version; /* major << 16 | minor << 8 | patch */
    uint32_t load_addr;
    uint32_t image_size;
    uint32_t hole_offset;
    uint32_t hole_size;
    uint32_t crc32;
};

_Static_assert(sizeof(struct fc_image_header) == 36, "image header is 36 bytes");

extern const struct fc_image_header fc_image_header;

#endif
