/* The V4L2 camera backend at the ioctl boundary.
 * SPDX-License-Identifier: MIT
 *
 *   test_camera_v4l2               every test, against the fake device (fake_v4l2.c)
 *   test_camera_v4l2 /dev/videoN   the device-independent part (formats, negotiation, controls' ranges, streaming
 *                                  and buffer bookkeeping) against a real driver, e.g. vivid or v4l2loopback in a VM
 *   test_camera_v4l2 --env         the same for $FILTERCAM_TEST_V4L2_DEVICE; skipped (77) when it is not set
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <linux/videodev2.h>

#include "camera/format.h"
#include "camera/v4l2/v4l2_sys.h"
#include "camera_check.h"
#include "fake_v4l2.h"
#include "fcsim/sim.h"
#include "filtercam/camera.h"
#include "filtercam/gantry.h"
#include "filtercam/transport.h"
#include "filtercam/transport_sim.h"
#include "sim_rig.h"

#define EXPECT_MSG(cam, needle)                                                                                        \
    do {                                                                                                               \
        if (!strstr(fc_camera_last_error(cam), (needle))) {                                                            \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: message '%s' lacks '%s'\n", __FILE__, __LINE__, fc_camera_last_error(cam),         \
                    (needle));                                                                                         \
        }                                                                                                              \
    } while (0)

/* Where the tests run: the fake, or a real device whose driver makes frames by itself. */
static const fc_v4l2_sys *g_sys = &fake_v4l2_sys;
static char g_uri[FC_CAMERA_URI_MAX] = "v4l2:" FAKE_V4L2_PATH;
static int g_fake = 1;

static void produce(uint32_t n)
{
    if (g_fake) {
        fake_v4l2_produce(n);
    }
}

static fake_v4l2_config fake_config(uint32_t fourcc)
{
    fake_v4l2_config c = {.formats = {fourcc}, .nformats = 1, .width = 64, .height = 8};
    return c;
}

static fc_camera *open_uri(const char *uri)
{
    fc_camera *cam = NULL;
    char err[FC_CAMERA_ERR_MAX];
    fc_result rc = fc_camera_open_v4l2_sys(uri, g_sys, &cam, err, sizeof err);
    if (rc != FC_OK) {
        fprintf(stderr, "open %s: %s\n", uri, err);
        g_failures++;
    }
    return cam;
}

/* ---------------------------------------------------------------- device-independent tests */

static fc_result configure_default(fc_camera *cam, uint32_t buffers, fc_camera_config *applied)
{
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.buffers = buffers;
    fc_camera_ranges r;
    if (fc_camera_ranges_get(cam, &r) == FC_OK && r.exposure_max_us > 0) {
        cfg.exposure_us =
            r.exposure_min_us > 1000 ? r.exposure_min_us : (r.exposure_max_us < 1000 ? r.exposure_max_us : 1000);
    }
    if (r.gain_max > 0) {
        cfg.gain = r.gain_min > 1 ? r.gain_min : (r.gain_max < 1 ? r.gain_max : 1);
    }
    return fc_camera_configure(cam, &cfg, applied);
}

static void test_formats_listed(void)
{
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_format f[64];
    size_t n = 0;
    EXPECT_OK(fc_camera_formats(cam, f, 64, &n));
    EXPECT(n > 0);
    for (size_t i = 0; i < n && i < 64; i++) {
        EXPECT(f[i].bits >= 8 && f[i].bits <= 16);
        EXPECT(f[i].width_min >= 1 && f[i].width_min <= f[i].width_max);
    }
    fc_camera_desc d;
    EXPECT_OK(fc_camera_describe(cam, &d));
    EXPECT(strcmp(d.uri, g_uri) == 0);
    EXPECT(d.name[0] != '\0');
    fc_camera_close(cam);
}

static void test_exposure_out_of_range(void)
{
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_ranges r;
    EXPECT_OK(fc_camera_ranges_get(cam, &r));
    if (r.exposure_max_us > 0) {
        fc_camera_config cfg;
        fc_camera_config_init(&cfg);
        cfg.exposure_us = r.exposure_max_us * 2;
        EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_INVALID_ARGUMENT);
        EXPECT_MSG(cam, "outside the camera's range");
        EXPECT_MSG(cam, g_uri);
        /* Nothing was half-applied: starting is refused until a configure succeeds. */
        EXPECT_RESULT(fc_camera_start(cam), FC_ERR_STATE);
    }
    fc_camera_close(cam);
}

/* Stream, check sequence bookkeeping, release and requeue, stop and restart. */
static void test_stream_bookkeeping(void)
{
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_config applied;
    EXPECT_OK(configure_default(cam, 4, &applied));
    EXPECT(applied.buffers >= 2);
    EXPECT_OK(fc_camera_start(cam));
    int64_t last = -1;
    uint64_t dropped = 0, renumbered = 0;
    for (int k = 0; k < 8; k++) {
        produce(1);
        fc_camera_frame f;
        fc_result rc = fc_camera_dequeue(cam, 3000, &f);
        EXPECT_OK(rc);
        if (rc != FC_OK) {
            break;
        }
        EXPECT(f.width == applied.width && f.height == applied.height);
        EXPECT(f.stride >= f.width * (f.sample == FC_SAMPLE_U8 ? 1u : 2u));
        EXPECT(f.data != NULL);
        EXPECT((int64_t)f.info.sequence > last);
        if (last >= 0) {
            EXPECT_EQ(f.info.dropped_before, (int64_t)f.info.sequence - last - 1);
        }
        dropped += f.info.dropped_before;
        renumbered += f.info.renumbered;
        last = (int64_t)f.info.sequence;
        EXPECT(f.info.timestamp_ns > 0);
        EXPECT_OK(fc_camera_release(cam, &f));
    }
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.delivered, 8);
    EXPECT_EQ(st.dropped, dropped);
    EXPECT_EQ(st.renumbered, renumbered);
    if (renumbered) {
        printf("the driver numbered %llu of 8 frames not after the previous one (renumbered)\n",
               (unsigned long long)renumbered);
    }
    EXPECT_EQ(st.requeued, 8);
    EXPECT_OK(fc_camera_stop(cam));
    EXPECT_OK(fc_camera_start(cam));
    produce(1);
    fc_camera_frame f;
    EXPECT_OK(fc_camera_dequeue(cam, 3000, &f));
    EXPECT_OK(fc_camera_release(cam, &f));
    EXPECT_RESULT(fc_camera_release(cam, &f), FC_ERR_STATE); /* twice */
    EXPECT_OK(fc_camera_stop(cam));
    fc_camera_close(cam);
}

/* ---------------------------------------------------------------- fake-only tests */

static void expect_open_fails(int err, fc_result want, const char *needle)
{
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y10);
    c.open_errno = err;
    fake_v4l2_reset(&c);
    fc_camera *cam = NULL;
    char msg[FC_CAMERA_ERR_MAX] = "";
    EXPECT_RESULT(fc_camera_open_v4l2_sys(g_uri, g_sys, &cam, msg, sizeof msg), want);
    EXPECT(cam == NULL);
    if (!strstr(msg, needle) || !strstr(msg, g_uri)) {
        g_failures++;
        fprintf(stderr, "open error '%s' lacks '%s' or the URI\n", msg, needle);
    }
}

static void test_open_errors(void)
{
    fc_camera *cam = NULL;
    char msg[FC_CAMERA_ERR_MAX] = "";
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y10);
    fake_v4l2_reset(&c);
    EXPECT_RESULT(fc_camera_open_v4l2_sys("v4l2:/dev/video99", g_sys, &cam, msg, sizeof msg), FC_ERR_NO_DEVICE);
    EXPECT(strstr(msg, "camera list") != NULL && strstr(msg, "/dev/video99") != NULL);
    EXPECT_RESULT(fc_camera_open_v4l2_sys("v4l2:video7", g_sys, &cam, msg, sizeof msg), FC_ERR_INVALID_ARGUMENT);
    EXPECT_RESULT(fc_camera_open_v4l2_sys("v4l2:" FAKE_V4L2_PATH "?nonsense=1", g_sys, &cam, msg, sizeof msg),
                  FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(msg, "nonsense") != NULL);
    EXPECT_RESULT(fc_camera_open_v4l2_sys("v4l2:" FAKE_V4L2_PATH "?clock=realtime", g_sys, &cam, msg, sizeof msg),
                  FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(msg, "clock must be 'monotonic'") != NULL);
    EXPECT_RESULT(fc_camera_open("webcam0", &cam, msg, sizeof msg), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(msg, "v4l2:/dev/videoN") != NULL);
    expect_open_fails(EACCES, FC_ERR_ACCESS, "video' group");
    expect_open_fails(EBUSY, FC_ERR_BUSY, "another program");
    c.no_streaming = 1;
    fake_v4l2_reset(&c);
    EXPECT_RESULT(fc_camera_open_v4l2_sys(g_uri, g_sys, &cam, msg, sizeof msg), FC_ERR_UNSUPPORTED);
    EXPECT(strstr(msg, "streaming") != NULL);
    EXPECT_EQ(fake_v4l2_get().open_fds, 0); /* nothing left open */
}

static void test_list(void)
{
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y10);
    fake_v4l2_reset(&c);
    fc_camera_desc d[4];
    size_t n = 0;
    EXPECT_OK(fc_camera_v4l2_list_sys(g_sys, d, 4, &n));
    EXPECT_EQ(n, 1);
    EXPECT(strcmp(d[0].uri, "v4l2:" FAKE_V4L2_PATH) == 0);
    EXPECT(strcmp(d[0].driver, "fake") == 0);
    EXPECT_EQ(fake_v4l2_get().open_fds, 0);
}

static void test_negotiation(void)
{
    fake_v4l2_config c = {.formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_SRGGB10P, V4L2_PIX_FMT_Y12},
                          .nformats = 3,
                          .width = 64,
                          .height = 8};
    fake_v4l2_reset(&c);
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_format f[8];
    size_t n = 0;
    EXPECT_OK(fc_camera_formats(cam, f, 8, &n));
    EXPECT_EQ(n, 4); /* two raw formats (MJPG is not raw), two sizes each */
    EXPECT_EQ(f[0].fourcc, V4L2_PIX_FMT_SRGGB10P);
    EXPECT_EQ(f[0].packing, FC_PACKING_MIPI);
    EXPECT_EQ(f[0].layout, FC_LAYOUT_BAYER_RGGB);
    EXPECT_EQ(f[2].fourcc, V4L2_PIX_FMT_Y12);
    fc_camera_config cfg, got;
    fc_camera_config_init(&cfg);
    /* Unsupported format: a clear error naming what is offered. */
    cfg.fourcc = V4L2_PIX_FMT_Y16;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, "Y16 is not offered");
    EXPECT_MSG(cam, "pRAA");
    cfg.fourcc = V4L2_PIX_FMT_Y12;
    cfg.width = 50;
    cfg.height = 8;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, "50x8");
    /* The half size, explicitly; then the default (largest) size. */
    cfg.width = 32;
    cfg.height = 4;
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    EXPECT_EQ(got.width, 32);
    EXPECT_EQ(got.fourcc, V4L2_PIX_FMT_Y12);
    cfg.width = cfg.height = 0;
    cfg.fourcc = 0;
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    EXPECT_EQ(got.fourcc, V4L2_PIX_FMT_SRGGB10P);
    EXPECT_EQ(got.width, 64);
    EXPECT_EQ(got.height, 8);
    fc_camera_close(cam);
    EXPECT_EQ(fake_v4l2_get().mapped, 0);

    /* A device with only non-raw formats. */
    fake_v4l2_config webcam = {
        .formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV}, .nformats = 2, .width = 64, .height = 8};
    fake_v4l2_reset(&webcam);
    cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_config_init(&cfg);
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, "MJPG, YUYV");
    fc_camera_close(cam);
}

/* Every sample of a dequeued frame equals the fake's pattern for that frame. */
static int frame_matches(const fc_camera_frame *f)
{
    for (uint32_t y = 0; y < f->height; y++) {
        const uint8_t *row = (const uint8_t *)f->data + y * f->stride;
        for (uint32_t x = 0; x < f->width; x++) {
            const uint32_t v = f->sample == FC_SAMPLE_U8 ? row[x] : ((const uint16_t *)(const void *)row)[x];
            if (v != fake_v4l2_sample((uint32_t)f->info.sequence, x, y, f->info.bits)) {
                return 0;
            }
        }
    }
    return 1;
}

static void test_each_format(void)
{
    static const uint32_t fourccs[] = {
        V4L2_PIX_FMT_GREY,     V4L2_PIX_FMT_Y10,      V4L2_PIX_FMT_Y12,     V4L2_PIX_FMT_Y16,     V4L2_PIX_FMT_Y10P,
        V4L2_PIX_FMT_SRGGB8,   V4L2_PIX_FMT_SBGGR10,  V4L2_PIX_FMT_SGRBG12, V4L2_PIX_FMT_SGBRG16, V4L2_PIX_FMT_SRGGB10P,
        V4L2_PIX_FMT_SBGGR12P, V4L2_PIX_FMT_SGRBG14P, V4L2_PIX_FMT_SGBRG10P};
    for (size_t k = 0; k < sizeof fourccs / sizeof fourccs[0]; k++) {
        fake_v4l2_config c = fake_config(fourccs[k]);
        c.stride_pad = 12; /* lines longer than the samples need */
        fake_v4l2_reset(&c);
        fc_camera *cam = open_uri(g_uri);
        if (!cam) {
            return;
        }
        fc_camera_config cfg;
        fc_camera_config_init(&cfg);
        EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
        EXPECT_OK(fc_camera_start(cam));
        fake_v4l2_skip(5); /* so that the frame's pattern is not frame 0's */
        produce(1);
        fc_camera_frame f;
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
        fc_camera_format want;
        fc_format_lookup(fourccs[k], &want);
        EXPECT_EQ(f.info.bits, want.bits);
        EXPECT_EQ(f.info.sequence, 5);
        EXPECT_EQ(f.zero_copy, want.packing != FC_PACKING_MIPI);
        EXPECT_EQ(f.sample, want.bits == 8 ? FC_SAMPLE_U8 : FC_SAMPLE_U16);
        if (!frame_matches(&f)) {
            g_failures++;
            fprintf(stderr, "format %s: samples differ from the pattern\n", want.name);
        }
        EXPECT_OK(fc_camera_release(cam, &f));
        fc_camera_close(cam);
    }
}

/* The fast unpacker against the bit-by-bit reference, on random bytes. */
static void test_unpack_reference(void)
{
    uint64_t s = 12345;
    for (uint32_t bits = 10; bits <= 14; bits += 2) {
        enum { W = 96 };
        uint8_t packed[W * 2];
        for (size_t i = 0; i < sizeof packed; i++) {
            s = s * 6364136223846793005ull + 1442695040888963407ull;
            packed[i] = (uint8_t)(s >> 56);
        }
        uint16_t fast[W], ref[W];
        fc_unpack_mipi_row(bits, packed, fast, W);
        fake_mipi_unpack_row(bits, packed, W, ref);
        EXPECT(memcmp(fast, ref, sizeof fast) == 0);
        /* Known patterns: all ones, a single set bit walking through each sample. */
        uint16_t in[W], out[W];
        for (uint32_t bit = 0; bit < bits; bit++) {
            for (uint32_t x = 0; x < W; x++) {
                in[x] = (uint16_t)((x % bits == bit) ? 1u << bit : 0u);
            }
            fake_mipi_pack_row(bits, in, W, packed);
            fc_unpack_mipi_row(bits, packed, out, W);
            EXPECT(memcmp(in, out, sizeof in) == 0);
        }
        for (uint32_t x = 0; x < W; x++) {
            in[x] = (uint16_t)((1u << bits) - 1u);
        }
        fake_mipi_pack_row(bits, in, W, packed);
        fc_unpack_mipi_row(bits, packed, out, W);
        EXPECT(memcmp(in, out, sizeof in) == 0);
    }
}

static void test_controls(void)
{
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y10);
    c.trigger_menu = 1;
    fake_v4l2_reset(&c);
    fc_camera *cam = open_uri("v4l2:" FAKE_V4L2_PATH "?gain_db=0.1&black=60");
    if (!cam) {
        return;
    }
    fc_camera_ranges r;
    EXPECT_OK(fc_camera_ranges_get(cam, &r));
    EXPECT_NEAR(r.exposure_min_us, 100, 1e-9);
    EXPECT_NEAR(r.exposure_max_us, 1e6, 1e-6);
    EXPECT_NEAR(r.gain_min, 1.0, 1e-12);
    EXPECT_NEAR(r.gain_max, 251.18864315, 1e-6); /* 48 dB */
    EXPECT_EQ(r.trigger_modes, 7);
    fc_camera_config cfg, got;
    fc_camera_config_init(&cfg);
    cfg.exposure_us = 12345; /* rounds to 123 × 100 µs */
    cfg.gain = 2.0;          /* 6.02 dB → 60 steps of 0.1 dB */
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    fake_v4l2_state st = fake_v4l2_get();
    EXPECT_EQ(st.auto_exposure, V4L2_EXPOSURE_MANUAL);
    EXPECT_EQ(st.exposure, 123);
    EXPECT_EQ(st.gain, 60);
    EXPECT_EQ(st.trigger, 0);
    EXPECT_NEAR(got.exposure_us, 12300, 1e-9);
    EXPECT_NEAR(got.gain, 1.9952623149688795, 1e-12);
    cfg.gain = 1000;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_INVALID_ARGUMENT);
    EXPECT_MSG(cam, "gain 1000 is outside");
    /* Trigger modes through the menu control. */
    cfg.gain = 1;
    cfg.trigger = FC_TRIGGER_PULSE_WIDTH;
    cfg.exposure_us = 2e6; /* the pulse width: not limited by the exposure control */
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    EXPECT_EQ(fake_v4l2_get().trigger, 2);
    EXPECT_OK(fc_camera_start(cam));
    EXPECT_RESULT(fc_camera_set_trigger(cam, FC_TRIGGER_EXTERNAL), FC_ERR_STATE);
    produce(1);
    fc_camera_frame f;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_NEAR(f.info.exposure_us, 2e6, 1e-9);
    EXPECT_NEAR(f.info.black_level, 60, 1e-12);
    EXPECT_EQ(f.info.white_level, 1023);
    EXPECT_OK(fc_camera_release(cam, &f));
    /* Exposure changes while streaming apply to the control and to later frames' metadata. */
    EXPECT_OK(fc_camera_stop(cam));
    EXPECT_OK(fc_camera_set_trigger(cam, FC_TRIGGER_EXTERNAL));
    EXPECT_EQ(fake_v4l2_get().trigger, 1);
    EXPECT_OK(fc_camera_start(cam));
    produce(1);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_OK(fc_camera_release(cam, &f));
    EXPECT_OK(fc_camera_set_exposure(cam, 500));
    EXPECT_EQ(fake_v4l2_get().exposure, 5);
    /* The frames in flight at the change (every buffer the driver held) may be exposed with the old value: they
     * are discarded and reported as dropped before the first frame of the new exposure. */
    const uint32_t in_flight = fake_v4l2_get().queued;
    EXPECT(in_flight >= 1);
    produce(in_flight);
    EXPECT_RESULT(fc_camera_dequeue(cam, 50, &f), FC_ERR_TIMEOUT); /* all of them discarded, none delivered */
    produce(1);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_NEAR(f.info.exposure_us, 500, 1e-9);
    EXPECT_EQ(f.info.dropped_before, in_flight);
    EXPECT_EQ(f.info.sequence, 1 + in_flight);
    EXPECT_OK(fc_camera_release(cam, &f));
    fc_camera_stats counts;
    EXPECT_OK(fc_camera_stats_get(cam, &counts));
    EXPECT_EQ(counts.dropped, in_flight);
    fc_camera_close(cam);

    /* No trigger control: a clear error, unless a sysfs parameter is named. */
    c.trigger_menu = 0;
    fake_v4l2_reset(&c);
    cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_config_init(&cfg);
    cfg.trigger = FC_TRIGGER_PULSE_WIDTH;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, "trigger_param=");
    fc_camera_close(cam);
    cam = open_uri("v4l2:" FAKE_V4L2_PATH "?trigger_param=" FAKE_V4L2_TRIGGER_PARAM "&pulse_offset_us=14.26");
    if (!cam) {
        return;
    }
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_INVALID_ARGUMENT);
    EXPECT_MSG(cam, "needs the exposure"); /* pulse-width mode: the pulse width must be known */
    cfg.exposure_us = 10000;
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    EXPECT_EQ(fake_v4l2_get().sysfs_trigger, 1);
    EXPECT_NEAR(got.exposure_us, 10014.26, 1e-9); /* the imx296's exposure: low pulse width + 14.26 µs */
    cfg.trigger = FC_TRIGGER_EXTERNAL;            /* the imx296's parameter has no edge mode */
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    cfg.trigger = FC_TRIGGER_FREE_RUN;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_EQ(fake_v4l2_get().sysfs_trigger, 0);
    fc_camera_close(cam);

    /* Exposure counted in lines: line time (width + HBLANK) / PIXEL_RATE = (64 + 100) / 100 MHz = 1.64 µs. */
    c.exposure_in_lines = 1;
    fake_v4l2_reset(&c);
    cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    EXPECT_OK(fc_camera_ranges_get(cam, &r)); /* before configure: the current format's line */
    EXPECT_NEAR(r.exposure_min_us, 1.64, 1e-12);
    fc_camera_config_init(&cfg);
    cfg.exposure_us = 1640;
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    EXPECT_EQ(fake_v4l2_get().exposure, 1000);
    EXPECT_NEAR(got.exposure_us, 1640, 1e-9);
    EXPECT_OK(fc_camera_ranges_get(cam, &r));
    EXPECT_NEAR(r.exposure_max_us, 16400, 1e-9);
    fc_camera_close(cam);
}

/* Without an exposure request the current exposure is kept and read back, not overwritten. */
static void test_exposure_kept(void)
{
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y10);
    fake_v4l2_reset(&c);
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_config cfg, got;
    fc_camera_config_init(&cfg);
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    const fake_v4l2_state st = fake_v4l2_get();
    EXPECT_EQ(st.exposure, 100); /* the fake's current value, untouched */
    EXPECT_EQ(st.auto_exposure, V4L2_EXPOSURE_MANUAL);
    EXPECT_NEAR(got.exposure_us, 10000, 1e-9);
    EXPECT_OK(fc_camera_start(cam));
    produce(1);
    fc_camera_frame f;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_EQ(f.info.exposure_known, 1);
    EXPECT_NEAR(f.info.exposure_us, 10000, 1e-9);
    EXPECT_OK(fc_camera_release(cam, &f));
    fc_camera_close(cam);
}

/* A node with neither an exposure nor a trigger-mode control (vivid, v4l2loopback): it free-runs; asking it for an
 * exposure or a trigger mode is a clear FC_ERR_UNSUPPORTED; its frames say that the exposure is unknown. */
static void test_no_exposure_control(void)
{
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_GREY);
    c.no_exposure = 1;
    c.no_gain = 1;
    fake_v4l2_reset(&c);
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_ranges r;
    EXPECT_OK(fc_camera_ranges_get(cam, &r));
    EXPECT(r.exposure_min_us == 0 && r.exposure_max_us == 0 && r.exposure_step_us == 0);
    EXPECT_EQ(r.trigger_modes, FC_TRIGGER_BIT(FC_TRIGGER_FREE_RUN));
    EXPECT(r.gain_max == 0);
    fc_camera_config cfg, got;
    fc_camera_config_init(&cfg);
    cfg.exposure_us = 5000;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, g_uri);
    EXPECT_MSG(cam, "has no exposure control");
    EXPECT_MSG(cam, "V4L2_CID_EXPOSURE_ABSOLUTE");
    EXPECT_RESULT(fc_camera_start(cam), FC_ERR_STATE); /* nothing half-configured */
    fc_camera_config_init(&cfg);
    cfg.trigger = FC_TRIGGER_EXTERNAL;
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, g_uri);
    EXPECT_MSG(cam, "no 'Trigger Mode' control");
    /* The defaults: free-run, the driver's own timing. */
    fc_camera_config_init(&cfg);
    EXPECT_OK(fc_camera_configure(cam, &cfg, &got));
    EXPECT(isnan(got.exposure_us));
    EXPECT_EQ(got.trigger, FC_TRIGGER_FREE_RUN);
    EXPECT_RESULT(fc_camera_set_exposure(cam, 1000), FC_ERR_UNSUPPORTED);
    EXPECT_MSG(cam, "has no exposure control");
    EXPECT_RESULT(fc_camera_set_trigger(cam, FC_TRIGGER_PULSE_WIDTH), FC_ERR_UNSUPPORTED);
    EXPECT_RESULT(fc_camera_set_gain(cam, 2.0), FC_ERR_UNSUPPORTED);
    EXPECT_OK(fc_camera_start(cam));
    for (uint32_t k = 0; k < 3; k++) {
        produce(1);
        fc_camera_frame f;
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
        EXPECT_EQ(f.info.sequence, k);
        EXPECT_EQ(f.info.exposure_known, 0);
        EXPECT(isnan(f.info.exposure_us));
        EXPECT_EQ(f.info.late, 0); /* judged from the timestamp alone, not from a made-up exposure */
        EXPECT_OK(fc_camera_release(cam, &f));
    }
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.delivered, 3);
    EXPECT_EQ(st.late, 0);
    fc_camera_close(cam);
}

/* A fresh fake offering one format, opened, configured with `buffers` buffers and streaming; NULL on failure. */
static fc_camera *streaming_fake(uint32_t fourcc, uint32_t buffers)
{
    fake_v4l2_config c = fake_config(fourcc);
    fake_v4l2_reset(&c);
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return NULL;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.buffers = buffers;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
    return cam;
}

static void test_drops_and_requeue(void)
{
    fc_camera *cam = streaming_fake(V4L2_PIX_FMT_Y12, 4);
    if (!cam) {
        return;
    }
    EXPECT_EQ(fake_v4l2_get().buffers, 4);
    EXPECT_EQ(fake_v4l2_get().queued, 4);
    fc_camera_frame a, b, x, y, none;
    produce(2);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &a));
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &b));
    EXPECT_EQ(a.info.sequence, 0);
    EXPECT_EQ(b.info.sequence, 1);
    EXPECT_EQ(fake_v4l2_get().queued, 2);
    /* The caller holds two buffers: of three frames the driver can store two; the third is lost. */
    produce(3);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &x));
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &y));
    EXPECT_EQ(x.info.sequence, 2);
    EXPECT_EQ(y.info.sequence, 3);
    EXPECT_EQ(x.info.dropped_before + y.info.dropped_before, 0);
    /* Every buffer held: waiting is an error that says what to do. */
    EXPECT_RESULT(fc_camera_dequeue(cam, 1000, &none), FC_ERR_STATE);
    EXPECT_MSG(cam, "release frames");
    EXPECT(frame_matches(&a)); /* held buffers are untouched */
    EXPECT_OK(fc_camera_release(cam, &a));
    EXPECT_OK(fc_camera_release(cam, &b));
    EXPECT_OK(fc_camera_release(cam, &x));
    EXPECT_OK(fc_camera_release(cam, &y));
    EXPECT_EQ(fake_v4l2_get().queued, 4); /* requeued */
    produce(1);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &a));
    EXPECT_EQ(a.info.sequence, 5);
    EXPECT_EQ(a.info.dropped_before, 1); /* frame 4 */
    EXPECT_OK(fc_camera_release(cam, &a));
    fake_v4l2_skip(3);
    produce(1);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &a));
    EXPECT_EQ(a.info.sequence, 9);
    EXPECT_EQ(a.info.dropped_before, 3);
    EXPECT_OK(fc_camera_release(cam, &a));
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.dropped, 4);
    EXPECT_EQ(st.delivered, 6);
    /* Nothing produced: a timeout, promptly. */
    EXPECT_RESULT(fc_camera_dequeue(cam, 30, &a), FC_ERR_TIMEOUT);
    fc_camera_close(cam);
    EXPECT_EQ(fake_v4l2_get().open_fds, 0);
    EXPECT_EQ(fake_v4l2_get().mapped, 0);
}

/* A driver that gives a frame a number it already gave out (vivid under slow frame generation): the frame is
 * delivered, numbered after the previous one and flagged; later frames keep their numbers and gaps. */
static void test_repeated_sequence(void)
{
    fc_camera *cam = streaming_fake(V4L2_PIX_FMT_Y16, 4);
    if (!cam) {
        return;
    }
    fc_camera_frame f;
    const struct {
        uint32_t repeat, skip;
        uint64_t sequence;
        uint32_t renumbered, dropped_before;
    } want[] = {
        {0, 0, 0, 0, 0},                  /* frames 0 and 1 */
        {0, 0, 1, 0, 0}, {1, 0, 2, 1, 0}, /* numbered 1 again */
        {1, 0, 3, 1, 0},                  /* numbered 1 again: still after the last delivered */
        {0, 0, 4, 1, 0},                  /* numbered 2: behind the delivered 3 */
        {0, 1, 5, 1, 0},                  /* numbered 4 after a lost 3: the gap is hidden in the driver's own lag */
        {0, 1, 6, 0, 0},                  /* numbered 6 after a lost 5: the driver has caught up */
        {0, 2, 9, 0, 2},                  /* numbered 9 after two lost: a gap */
    };
    for (size_t k = 0; k < sizeof want / sizeof want[0]; k++) {
        fake_v4l2_repeat(want[k].repeat);
        fake_v4l2_skip(want[k].skip);
        produce(1);
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
        EXPECT_EQ(f.info.sequence, want[k].sequence);
        EXPECT_EQ(f.info.renumbered, want[k].renumbered);
        EXPECT_EQ(f.info.dropped_before, want[k].dropped_before);
        EXPECT_OK(fc_camera_release(cam, &f));
    }
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.renumbered, 4);
    EXPECT_EQ(st.dropped, 2);
    EXPECT_EQ(st.delivered, 8);
    fc_camera_close(cam);
}

static void test_streamoff_mid_frame(void)
{
    fc_camera *cam = streaming_fake(V4L2_PIX_FMT_Y10P, 3);
    if (!cam) {
        return;
    }
    produce(1);
    fc_camera_frame held;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &held));
    fake_v4l2_begin_frame(); /* frame 1 half written */
    EXPECT_OK(fc_camera_stop(cam));
    EXPECT_EQ(fake_v4l2_get().streaming, 0);
    EXPECT(frame_matches(&held)); /* still valid after stop */
    EXPECT_RESULT(fc_camera_dequeue(cam, 10, &held), FC_ERR_STATE);
    EXPECT_OK(fc_camera_start(cam));
    EXPECT_EQ(fake_v4l2_get().queued, 2); /* all but the held one */
    produce(1);
    fc_camera_frame f;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_EQ(f.info.sequence, 0);       /* a fresh stream: the half frame never arrives */
    EXPECT_EQ(f.info.dropped_before, 0); /* and the restart is not a drop */
    EXPECT(frame_matches(&f));
    EXPECT_OK(fc_camera_release(cam, &f));
    EXPECT_OK(fc_camera_release(cam, &held)); /* the frame from before the stop goes back into the queue */
    EXPECT_EQ(fake_v4l2_get().queued, 3);
    fc_camera_close(cam);
}

static void test_removal_mid_stream(void)
{
    fc_camera *cam = streaming_fake(V4L2_PIX_FMT_Y16, 4);
    if (!cam) {
        return;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    produce(1);
    fc_camera_frame held, f;
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &held));
    fake_v4l2_remove();
    EXPECT_RESULT(fc_camera_dequeue(cam, 1000, &f), FC_ERR_DISCONNECTED);
    EXPECT_MSG(cam, "unplugged");
    EXPECT_MSG(cam, g_uri);
    EXPECT_RESULT(fc_camera_dequeue(cam, 1000, &f), FC_ERR_DISCONNECTED);
    EXPECT_OK(fc_camera_release(cam, &held));
    EXPECT_OK(fc_camera_stop(cam));
    EXPECT_RESULT(fc_camera_configure(cam, &cfg, NULL), FC_ERR_DISCONNECTED);
    EXPECT_MSG(cam, "reconnect it");
    fc_camera_close(cam);
    EXPECT_EQ(fake_v4l2_get().open_fds, 0);
    EXPECT_EQ(fake_v4l2_get().mapped, 0);
}

static void *interrupt_later(void *arg)
{
    const struct timespec pause = {0, 20000000};
    nanosleep(&pause, NULL);
    fc_camera_interrupt(arg);
    return NULL;
}

static void test_interrupt_and_late(void)
{
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_GREY);
    fake_v4l2_reset(&c);
    fc_camera *cam = open_uri(g_uri);
    if (!cam) {
        return;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.exposure_us = 100;
    cfg.late_us = 2000;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
    pthread_t t;
    fc_camera_frame f;
    EXPECT_OK(pthread_create(&t, NULL, interrupt_later, cam));
    EXPECT_RESULT(fc_camera_dequeue(cam, -1, &f), FC_ERR_INTERRUPTED);
    pthread_join(t, NULL);
    /* Produced, then left in the queue for 10 ms: older than late_us when dequeued. */
    produce(1);
    const struct timespec pause = {0, 10000000};
    nanosleep(&pause, NULL);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_EQ(f.info.late, 1);
    EXPECT_OK(fc_camera_release(cam, &f));
    EXPECT_OK(fc_camera_stop(cam));
    cfg.late_us = 10000000;
    EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
    EXPECT_OK(fc_camera_start(cam));
    produce(1);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_EQ(f.info.late, 0);
    EXPECT_OK(fc_camera_release(cam, &f));
    fc_camera_stats st;
    EXPECT_OK(fc_camera_stats_get(cam, &st));
    EXPECT_EQ(st.late, 0); /* counted since the last start */
    fc_camera_close(cam);
}

/* With a controller attached, each frame's CLOCK_MONOTONIC timestamp is also given on the controller's clock: mapping
 * it back with the controller client's own device→host mapping returns the timestamp within the stated bound. */
static void test_controller_clock(void)
{
    struct fcsim_config sc;
    fcsim_config_default(&sc, 0);
    struct fcsim *sim = NULL;
    fc_gantry *g = sim_rig_open(&sc, &sim);
    fc_camera *cam = g ? streaming_fake(V4L2_PIX_FMT_Y10, 2) : NULL;
    if (!cam) {
        return;
    }
    fc_camera_frame f;
    produce(1);
    EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
    EXPECT_EQ(f.info.controller_time_valid, 0); /* no controller yet */
    EXPECT_OK(fc_camera_release(cam, &f));
    EXPECT_OK(fc_camera_attach_controller(cam, g));
    for (int k = 0; k < 3; k++) {
        produce(1);
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
        EXPECT_EQ(f.info.controller_time_valid, 1);
        int64_t host_us = 0;
        double bound = 0;
        EXPECT_EQ(fc_gantry_device_to_host(g, f.info.controller_us, &host_us, &bound), 0);
        EXPECT_NEAR((double)host_us, (double)f.info.timestamp_ns / 1000.0, 1.0 + 1e-3 * bound);
        EXPECT(f.info.controller_bound_us >= 0 && f.info.controller_bound_us < 1e6);
        EXPECT_OK(fc_camera_release(cam, &f));
    }
    EXPECT_OK(fc_camera_attach_controller(cam, NULL));
    fc_camera_close(cam);
    fc_gantry_close(g);
    fcsim_destroy(sim);
}

/* Buffers that leave the timestamp's clock unknown (flags 0, as v4l2loopback 0.12.7's): without clock=monotonic the
 * dequeue time stands in, with it the driver's stamp is taken — in both cases as an end-of-frame time. */
static void test_untyped_timestamps(void)
{
    const int64_t stamp_ns = 1000000000; /* 1 s after boot: long before any dequeue */
    for (int monotonic = 0; monotonic < 2; monotonic++) {
        fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y16);
        c.untyped_stamps = 1;
        fake_v4l2_reset(&c);
        fc_camera *cam = open_uri(monotonic ? "v4l2:" FAKE_V4L2_PATH "?clock=monotonic" : "v4l2:" FAKE_V4L2_PATH);
        if (!cam) {
            return;
        }
        fc_camera_config cfg;
        fc_camera_config_init(&cfg);
        cfg.buffers = 2;
        EXPECT_OK(fc_camera_configure(cam, &cfg, NULL));
        EXPECT_OK(fc_camera_start(cam));
        fake_v4l2_produce_at(stamp_ns);
        fc_camera_frame f;
        EXPECT_OK(fc_camera_dequeue(cam, 1000, &f));
        EXPECT_EQ(f.info.timestamp_eof, 1);
        if (monotonic) {
            EXPECT_EQ(f.info.timestamp_ns, stamp_ns);
        } else {
            EXPECT(f.info.timestamp_ns > stamp_ns);
        }
        EXPECT_OK(fc_camera_release(cam, &f));
        fc_camera_close(cam);
    }
}

int main(int argc, char **argv)
{
    if (argc > 1) {
        const char *device = strcmp(argv[1], "--env") == 0 ? getenv("FILTERCAM_TEST_V4L2_DEVICE") : argv[1];
        if (!device || !device[0]) {
            fprintf(stderr, "SKIP: FILTERCAM_TEST_V4L2_DEVICE is not set\n");
            return 77;
        }
        g_sys = &fc_v4l2_sys_kernel;
        g_fake = 0;
        snprintf(g_uri, sizeof g_uri, "v4l2:%s", device);
        test_formats_listed();
        test_exposure_out_of_range();
        test_stream_bookkeeping();
        TEST_DONE();
    }
    fake_v4l2_config c = fake_config(V4L2_PIX_FMT_Y10);
    fake_v4l2_reset(&c);
    test_formats_listed();
    test_exposure_out_of_range();
    test_stream_bookkeeping();
    test_open_errors();
    test_list();
    test_negotiation();
    test_each_format();
    test_unpack_reference();
    test_controls();
    test_exposure_kept();
    test_no_exposure_control();
    test_drops_and_requeue();
    test_repeated_sequence();
    test_streamoff_mid_frame();
    test_removal_mid_stream();
    test_interrupt_and_late();
    test_controller_clock();
    test_untyped_timestamps();
    TEST_DONE();
}
