/* libcamera raw formats ↔ V4L2 fourccs (libcamera/formats.h of 0.0.3 lists the libcamera side).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <time.h>

#include "libcamera_formats.h"

#include <linux/videodev2.h>

#include "../format.h"

#define DRM(a, b, c, d) ((uint32_t)(a) | ((uint32_t)(b) << 8) | ((uint32_t)(c) << 16) | ((uint32_t)(d) << 24))
/* fourcc_mod_code(MIPI, 1): MIPI CSI-2 packing. */
#define MOD_CSI2P       ((11ull << 56) | 1ull)

static const struct {
    uint32_t lc_fourcc;
    uint64_t modifier;
    uint32_t v4l2;
} k_map[] = {
    {DRM('R', '8', ' ', ' '), 0, V4L2_PIX_FMT_GREY},
    {DRM('R', '1', '0', ' '), 0, V4L2_PIX_FMT_Y10},
    {DRM('R', '1', '2', ' '), 0, V4L2_PIX_FMT_Y12},
    {DRM('R', '1', '6', ' '), 0, V4L2_PIX_FMT_Y16},
    {DRM('R', '1', '0', ' '), MOD_CSI2P, V4L2_PIX_FMT_Y10P},
    {DRM('R', 'G', 'G', 'B'), 0, V4L2_PIX_FMT_SRGGB8},
    {DRM('G', 'R', 'B', 'G'), 0, V4L2_PIX_FMT_SGRBG8},
    {DRM('G', 'B', 'R', 'G'), 0, V4L2_PIX_FMT_SGBRG8},
    {DRM('B', 'A', '8', '1'), 0, V4L2_PIX_FMT_SBGGR8},
    {DRM('R', 'G', '1', '0'), 0, V4L2_PIX_FMT_SRGGB10},
    {DRM('B', 'A', '1', '0'), 0, V4L2_PIX_FMT_SGRBG10},
    {DRM('G', 'B', '1', '0'), 0, V4L2_PIX_FMT_SGBRG10},
    {DRM('B', 'G', '1', '0'), 0, V4L2_PIX_FMT_SBGGR10},
    {DRM('R', 'G', '1', '2'), 0, V4L2_PIX_FMT_SRGGB12},
    {DRM('B', 'A', '1', '2'), 0, V4L2_PIX_FMT_SGRBG12},
    {DRM('G', 'B', '1', '2'), 0, V4L2_PIX_FMT_SGBRG12},
    {DRM('B', 'G', '1', '2'), 0, V4L2_PIX_FMT_SBGGR12},
    {DRM('R', 'G', 'B', '6'), 0, V4L2_PIX_FMT_SRGGB16},
    {DRM('G', 'R', '1', '6'), 0, V4L2_PIX_FMT_SGRBG16},
    {DRM('G', 'B', '1', '6'), 0, V4L2_PIX_FMT_SGBRG16},
    {DRM('B', 'Y', 'R', '2'), 0, V4L2_PIX_FMT_SBGGR16},
    {DRM('R', 'G', '1', '0'), MOD_CSI2P, V4L2_PIX_FMT_SRGGB10P},
    {DRM('B', 'A', '1', '0'), MOD_CSI2P, V4L2_PIX_FMT_SGRBG10P},
    {DRM('G', 'B', '1', '0'), MOD_CSI2P, V4L2_PIX_FMT_SGBRG10P},
    {DRM('B', 'G', '1', '0'), MOD_CSI2P, V4L2_PIX_FMT_SBGGR10P},
    {DRM('R', 'G', '1', '2'), MOD_CSI2P, V4L2_PIX_FMT_SRGGB12P},
    {DRM('B', 'A', '1', '2'), MOD_CSI2P, V4L2_PIX_FMT_SGRBG12P},
    {DRM('G', 'B', '1', '2'), MOD_CSI2P, V4L2_PIX_FMT_SGBRG12P},
    {DRM('B', 'G', '1', '2'), MOD_CSI2P, V4L2_PIX_FMT_SBGGR12P},
};

int fc_libcamera_format(uint32_t lc_fourcc, uint64_t modifier, fc_camera_format *out)
{
    for (size_t i = 0; i < sizeof k_map / sizeof k_map[0]; i++) {
        if (k_map[i].lc_fourcc == lc_fourcc && k_map[i].modifier == modifier) {
            return fc_format_lookup(k_map[i].v4l2, out);
        }
    }
    return -1;
}

int fc_libcamera_fourcc(uint32_t v4l2_fourcc, uint32_t *lc_fourcc, uint64_t *modifier)
{
    for (size_t i = 0; i < sizeof k_map / sizeof k_map[0]; i++) {
        if (k_map[i].v4l2 == v4l2_fourcc) {
            *lc_fourcc = k_map[i].lc_fourcc;
            *modifier = k_map[i].modifier;
            return 0;
        }
    }
    return -1;
}
