/* Raw pixel formats (V4L2 fourccs) and MIPI CSI-2 unpacking.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <time.h>

#include "format.h"

#include <linux/videodev2.h>
#include <string.h>
#include <strings.h>

/* Formats newer than some kernel headers. */
#ifndef V4L2_PIX_FMT_Y12P
#define V4L2_PIX_FMT_Y12P v4l2_fourcc('Y', '1', '2', 'P')
#endif
#ifndef V4L2_PIX_FMT_Y14P
#define V4L2_PIX_FMT_Y14P v4l2_fourcc('Y', '1', '4', 'P')
#endif

typedef struct format_entry {
    uint32_t fourcc;
    const char *long_name;
    fc_pixel_layout layout;
    fc_pixel_packing packing;
    uint32_t bits;
} format_entry;

#define MONO FC_LAYOUT_MONO
#define RGGB FC_LAYOUT_BAYER_RGGB
#define BGGR FC_LAYOUT_BAYER_BGGR
#define GRBG FC_LAYOUT_BAYER_GRBG
#define GBRG FC_LAYOUT_BAYER_GBRG
#define NONE FC_PACKING_NONE
#define MIPI FC_PACKING_MIPI

static const format_entry k_formats[] = {
    {V4L2_PIX_FMT_GREY, "GREY", MONO, NONE, 8},
    {V4L2_PIX_FMT_Y10, "Y10", MONO, NONE, 10},
    {V4L2_PIX_FMT_Y12, "Y12", MONO, NONE, 12},
    {V4L2_PIX_FMT_Y14, "Y14", MONO, NONE, 14},
    {V4L2_PIX_FMT_Y16, "Y16", MONO, NONE, 16},
    {V4L2_PIX_FMT_Y10P, "Y10P", MONO, MIPI, 10},
    {V4L2_PIX_FMT_Y12P, "Y12P", MONO, MIPI, 12},
    {V4L2_PIX_FMT_Y14P, "Y14P", MONO, MIPI, 14},
    {V4L2_PIX_FMT_SRGGB8, "SRGGB8", RGGB, NONE, 8},
    {V4L2_PIX_FMT_SBGGR8, "SBGGR8", BGGR, NONE, 8},
    {V4L2_PIX_FMT_SGRBG8, "SGRBG8", GRBG, NONE, 8},
    {V4L2_PIX_FMT_SGBRG8, "SGBRG8", GBRG, NONE, 8},
    {V4L2_PIX_FMT_SRGGB10, "SRGGB10", RGGB, NONE, 10},
    {V4L2_PIX_FMT_SBGGR10, "SBGGR10", BGGR, NONE, 10},
    {V4L2_PIX_FMT_SGRBG10, "SGRBG10", GRBG, NONE, 10},
    {V4L2_PIX_FMT_SGBRG10, "SGBRG10", GBRG, NONE, 10},
    {V4L2_PIX_FMT_SRGGB10P, "SRGGB10P", RGGB, MIPI, 10},
    {V4L2_PIX_FMT_SBGGR10P, "SBGGR10P", BGGR, MIPI, 10},
    {V4L2_PIX_FMT_SGRBG10P, "SGRBG10P", GRBG, MIPI, 10},
    {V4L2_PIX_FMT_SGBRG10P, "SGBRG10P", GBRG, MIPI, 10},
    {V4L2_PIX_FMT_SRGGB12, "SRGGB12", RGGB, NONE, 12},
    {V4L2_PIX_FMT_SBGGR12, "SBGGR12", BGGR, NONE, 12},
    {V4L2_PIX_FMT_SGRBG12, "SGRBG12", GRBG, NONE, 12},
    {V4L2_PIX_FMT_SGBRG12, "SGBRG12", GBRG, NONE, 12},
    {V4L2_PIX_FMT_SRGGB12P, "SRGGB12P", RGGB, MIPI, 12},
    {V4L2_PIX_FMT_SBGGR12P, "SBGGR12P", BGGR, MIPI, 12},
    {V4L2_PIX_FMT_SGRBG12P, "SGRBG12P", GRBG, MIPI, 12},
    {V4L2_PIX_FMT_SGBRG12P, "SGBRG12P", GBRG, MIPI, 12},
    {V4L2_PIX_FMT_SRGGB14, "SRGGB14", RGGB, NONE, 14},
    {V4L2_PIX_FMT_SBGGR14, "SBGGR14", BGGR, NONE, 14},
    {V4L2_PIX_FMT_SGRBG14, "SGRBG14", GRBG, NONE, 14},
    {V4L2_PIX_FMT_SGBRG14, "SGBRG14", GBRG, NONE, 14},
    {V4L2_PIX_FMT_SRGGB14P, "SRGGB14P", RGGB, MIPI, 14},
    {V4L2_PIX_FMT_SBGGR14P, "SBGGR14P", BGGR, MIPI, 14},
    {V4L2_PIX_FMT_SGRBG14P, "SGRBG14P", GRBG, MIPI, 14},
    {V4L2_PIX_FMT_SGBRG14P, "SGBRG14P", GBRG, MIPI, 14},
    {V4L2_PIX_FMT_SRGGB16, "SRGGB16", RGGB, NONE, 16},
    {V4L2_PIX_FMT_SBGGR16, "SBGGR16", BGGR, NONE, 16},
    {V4L2_PIX_FMT_SGRBG16, "SGRBG16", GRBG, NONE, 16},
    {V4L2_PIX_FMT_SGBRG16, "SGBRG16", GBRG, NONE, 16},
    /* The simulator's noise-free irradiance (not a V4L2 format: private fourcc). */
    {v4l2_fourcc('F', 'C', 'F', '1'), "FLOAT32", MONO, FC_PACKING_FLOAT, 32},
};

void fc_fourcc_name(uint32_t fourcc, char buf[8])
{
    for (int i = 0; i < 4; i++) {
        char c = (char)((fourcc >> (8 * i)) & 0xff);
        buf[i] = (c >= 0x20 && c < 0x7f) ? c : '?';
    }
    buf[4] = '\0';
    for (int i = 3; i > 0 && buf[i] == ' '; i--) {
        buf[i] = '\0';
    }
}

static void fill(const format_entry *e, fc_camera_format *out)
{
    memset(out, 0, sizeof *out);
    out->fourcc = e->fourcc;
    char shortname[8];
    fc_fourcc_name(e->fourcc, shortname);
    memcpy(out->name, shortname, sizeof shortname);
    out->layout = e->layout;
    out->packing = e->packing;
    out->bits = e->bits;
    out->sample = e->packing == FC_PACKING_FLOAT ? FC_SAMPLE_F32 : (e->bits == 8 ? FC_SAMPLE_U8 : FC_SAMPLE_U16);
}

int fc_format_lookup(uint32_t fourcc, fc_camera_format *out)
{
    for (size_t i = 0; i < sizeof k_formats / sizeof k_formats[0]; i++) {
        if (k_formats[i].fourcc == fourcc) {
            fill(&k_formats[i], out);
            return 0;
        }
    }
    return -1;
}

int fc_format_lookup_name(const char *name, fc_camera_format *out)
{
    for (size_t i = 0; i < sizeof k_formats / sizeof k_formats[0]; i++) {
        char shortname[8];
        fc_fourcc_name(k_formats[i].fourcc, shortname);
        if (strcasecmp(name, k_formats[i].long_name) == 0 || strcmp(name, shortname) == 0) {
            fill(&k_formats[i], out);
            return 0;
        }
    }
    return -1;
}

int fc_format_at(size_t i, fc_camera_format *out)
{
    if (i >= sizeof k_formats / sizeof k_formats[0]) {
        return -1;
    }
    fill(&k_formats[i], out);
    return 0;
}

uint32_t fc_format_sample_bytes(const fc_camera_format *f)
{
    return f->sample == FC_SAMPLE_F32 ? 4u : (f->sample == FC_SAMPLE_U16 ? 2u : 1u);
}

size_t fc_format_min_stride(const fc_camera_format *f, uint32_t width)
{
    if (f->packing == FC_PACKING_MIPI) {
        return ((size_t)width * f->bits + 7) / 8;
    }
    return (size_t)width * fc_format_sample_bytes(f);
}

/* MIPI CSI-2 RAW10/12/14: a group of n samples is n bytes of their 8 high bits, then their low (bits − 8) bits
 * concatenated least significant first (n = 4, 2, 4; 5, 3, 7 bytes per group). */
void fc_unpack_mipi_row(uint32_t bits, const uint8_t *src, uint16_t *dst, uint32_t width)
{
    uint32_t x = 0;
    if (bits == 10) {
        for (; x + 4 <= width; x += 4, src += 5) {
            const uint32_t lo = src[4];
            dst[x] = (uint16_t)((src[0] << 2) | (lo & 3u));
            dst[x + 1] = (uint16_t)((src[1] << 2) | ((lo >> 2) & 3u));
            dst[x + 2] = (uint16_t)((src[2] << 2) | ((lo >> 4) & 3u));
            dst[x + 3] = (uint16_t)((src[3] << 2) | (lo >> 6));
        }
    } else if (bits == 12) {
        for (; x + 2 <= width; x += 2, src += 3) {
            const uint32_t lo = src[2];
            dst[x] = (uint16_t)((src[0] << 4) | (lo & 15u));
            dst[x + 1] = (uint16_t)((src[1] << 4) | (lo >> 4));
        }
    } else if (bits == 14) {
        for (; x + 4 <= width; x += 4, src += 7) {
            const uint32_t lo = (uint32_t)src[4] | ((uint32_t)src[5] << 8) | ((uint32_t)src[6] << 16);
            dst[x] = (uint16_t)((src[0] << 6) | (lo & 63u));
            dst[x + 1] = (uint16_t)((src[1] << 6) | ((lo >> 6) & 63u));
            dst[x + 2] = (uint16_t)((src[2] << 6) | ((lo >> 12) & 63u));
            dst[x + 3] = (uint16_t)((src[3] << 6) | (lo >> 18));
        }
    }
}

uint32_t fc_format_group(const fc_camera_format *f)
{
    if (f->packing != FC_PACKING_MIPI) {
        return 1;
    }
    return f->bits == 12 ? 2u : 4u;
}
