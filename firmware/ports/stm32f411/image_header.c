/* The image header instance, placed by the linker script at 0x08000200 (section .fc_header). */
/* SPDX-License-Identifier: MIT */
#include "image_header.h"

#include "fcproto/codes.h"
#include "memory_map.h"

#ifndef FC_FW_VERSION_MAJOR
#error "the build defines FC_FW_VERSION_MAJOR/MINOR/PATCH from the project version"
#endif

__attribute__((section(".fc_header"), used)) const struct fc_image_header fc_image_header = {
    .magic = FC_IMAGE_MAGIC,
    .hdr_version = FC_IMAGE_HDR_VERSION,
    .hdr_size = (uint16_t)sizeof(struct fc_image_header),
    .board_id = FCP_BOARD_STM32F411_BLACKPILL,
    .reserved = 0u,
    .fw_version =
        ((uint32_t)FC_FW_VERSION_MAJOR << 16) | ((uint32_t)FC_FW_VERSION_MINOR << 8) | (uint32_t)FC_FW_VERSION_PATCH,
    .load_addr = FC_FLASH_BASE,
    .image_size = 0u, /* stamped */
    .hole_offset = FC_CFG_HOLE_OFFSET,
    .hole_size = FC_CFG_HOLE_SIZE,
    .crc32 = 0u, /* stamped */
};
