/* The libcamera shim without a camera: zero cameras enumerated, clear errors for missing cameras and bad URIs,
 * and the raw-format mapping to V4L2 fourccs. (Configuration against a real pipeline: vimc, in a VM.)
 * The shim is the module libfiltercam-libcamera.so (FILTERCAM_LIBCAMERA_MODULE names it here): libcamera must not
 * be in the process before the first libcamera: use. With --missing (the variable naming a file that does not
 * exist): libcamera: URIs fail with FC_ERR_UNSUPPORTED naming the module and the remedy, the other cameras list.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <stdlib.h>
#include <string.h>

#include <linux/videodev2.h>

#include "camera/libcamera/libcamera_formats.h"
#include "camera/libcamera/libcamera_module.h"
#include "check.h"
#include "filtercam/camera.h"

static void expect_open(const char *uri, fc_result want, const char *needle)
{
    fc_camera *cam = NULL;
    char err[FC_CAMERA_ERR_MAX] = "";
    fc_result rc = fc_camera_open(uri, &cam, err, sizeof err);
    EXPECT_EQ(rc, want);
    EXPECT(cam == NULL);
    if (!strstr(err, needle) || !strstr(err, uri)) {
        g_failures++;
        fprintf(stderr, "open %s: '%s' lacks '%s' or the URI\n", uri, err, needle);
    }
}

/* Whether libcamera's library is mapped into this process. */
static int libcamera_loaded(void)
{
    FILE *f = fopen("/proc/self/maps", "r");
    if (!f) {
        return -1;
    }
    char line[1024];
    int found = 0;
    while (!found && fgets(line, sizeof line, f)) {
        found = strstr(line, "/libcamera.so") != NULL;
    }
    fclose(f);
    return found;
}

static void test_module_missing(void)
{
    const char *path = getenv(FC_LIBCAMERA_MODULE_ENV);
    EXPECT(path != NULL);
    expect_open("libcamera:0", FC_ERR_UNSUPPORTED, FC_LIBCAMERA_MODULE_ENV);
    expect_open("libcamera:0", FC_ERR_UNSUPPORTED, path ? path : "?"); /* the second time from the remembered cause */
    fc_camera_desc d[64];
    size_t n = 0;
    char err[FC_CAMERA_ERR_MAX] = "";
    EXPECT_OK(fc_camera_list(d, 64, &n, err, sizeof err)); /* the other backends still list */
    if (!strstr(err, "did not load") || !path || !strstr(err, path)) {
        g_failures++;
        fprintf(stderr, "list: '%s' does not say that the module did not load\n", err);
    }
    EXPECT_EQ(libcamera_loaded(), 0);
}

static size_t libcamera_cameras(void)
{
    fc_camera_desc d[64];
    size_t n = 0, found = 0;
    char err[256] = "";
    EXPECT_OK(fc_camera_list(d, 64, &n, err, sizeof err));
    for (size_t i = 0; i < n && i < 64; i++) {
        found += d[i].backend == FC_CAMERA_LIBCAMERA;
    }
    if (err[0]) {
        fprintf(stderr, "list: %s\n", err);
    }
    return found;
}

static void test_formats(void)
{
    fc_camera_format f;
    EXPECT_EQ(fc_libcamera_format(0x20303152u /* 'R10 ' */, (11ull << 56) | 1, &f), 0);
    EXPECT_EQ(f.fourcc, V4L2_PIX_FMT_Y10P);
    EXPECT_EQ(f.packing, FC_PACKING_MIPI);
    EXPECT_EQ(fc_libcamera_format(0x36424752u /* 'RGB6' */, 0, &f), 0);
    EXPECT_EQ(f.fourcc, V4L2_PIX_FMT_SRGGB16);
    EXPECT_EQ(f.bits, 16);
    EXPECT_EQ(fc_libcamera_format(0x56595559u /* 'YUYV' */, 0, &f), -1);
    /* Every mapped V4L2 format maps back to itself. */
    static const uint32_t v4l2[] = {V4L2_PIX_FMT_GREY,    V4L2_PIX_FMT_Y10,      V4L2_PIX_FMT_Y12,
                                    V4L2_PIX_FMT_Y10P,    V4L2_PIX_FMT_SBGGR10P, V4L2_PIX_FMT_SGRBG12P,
                                    V4L2_PIX_FMT_SGBRG16, V4L2_PIX_FMT_SRGGB8};
    for (size_t i = 0; i < sizeof v4l2 / sizeof v4l2[0]; i++) {
        uint32_t lc = 0;
        uint64_t mod = 0;
        EXPECT_EQ(fc_libcamera_fourcc(v4l2[i], &lc, &mod), 0);
        EXPECT_EQ(fc_libcamera_format(lc, mod, &f), 0);
        EXPECT_EQ(f.fourcc, v4l2[i]);
    }
    uint32_t lc;
    uint64_t mod;
    EXPECT_EQ(fc_libcamera_fourcc(V4L2_PIX_FMT_SRGGB14P, &lc, &mod), -1); /* libcamera 0.0.3 has no 14-bit */
}

int main(int argc, char **argv)
{
    setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
    test_formats();
    EXPECT_EQ(libcamera_loaded(), 0); /* libfiltercam alone does not bring libcamera */
    if (argc > 1 && strcmp(argv[1], "--missing") == 0) {
        test_module_missing();
        TEST_DONE();
    }
    const size_t n = libcamera_cameras();
    EXPECT_EQ(libcamera_loaded(), 1); /* listing loaded the module and libcamera */
    if (n > 0) {
        fprintf(stderr, "SKIP: this machine has %zu libcamera camera(s); the zero-camera checks need none\n", n);
        TEST_DONE();
    }
    expect_open("libcamera:0", FC_ERR_NO_DEVICE, "0 cameras found");
    expect_open("libcamera:/base/soc/i2c0mux/i2c@1/imx296@1a", FC_ERR_NO_DEVICE, "camera list");
    expect_open("libcamera:", FC_ERR_INVALID_ARGUMENT, "libcamera:0");
    expect_open("libcamera:0?colour=1", FC_ERR_INVALID_ARGUMENT, "colour");
    TEST_DONE();
}
