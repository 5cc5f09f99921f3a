/* camera_feed: see camera_feed.h. The frames come from the host library's simulated camera (filtercam/camera_sim.h)
 * following this process's simulated controller, so the scene, the forward model and the sensor model are the ones
 * the in-process scans use; this file only carries them to a V4L2 output node through mmap streaming (VIDIOC_QBUF
 * with the frame's timestamp, which v4l2loopback hands to its readers unchanged).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "camera_feed.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fcsim/sim.h"
#include "filtercam/camera.h"
#include "filtercam/camera_sim.h"

enum { FEED_BUFFERS = 4, DEQUEUE_MS = 200 };

struct camera_feed {
    struct fcsim *sim;
    fc_camera *cam;
    int fd;
    uint32_t width, height;
    void *map[FEED_BUFFERS];
    size_t map_len[FEED_BUFFERS];
    uint64_t written;
    pthread_t thread;
    bool running;
    pthread_mutex_t mu; /* stop, rc, err */
    bool stop;
    fc_result rc;
    char err[256];
};

static fc_result fail(char *err, size_t errlen, fc_result rc, const char *fmt, ...)
{
    if (err && errlen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return rc;
}

static fc_result fail_errno(char *err, size_t errlen, const char *node, const char *what)
{
    const int e = errno;
    return fail(err, errlen, e == ENOENT || e == ENODEV ? FC_ERR_NO_DEVICE : FC_ERR_IO, "%s: %s: %s", node, what,
                strerror(e));
}

static int xioctl(int fd, unsigned long req, void *arg)
{
    int r;
    do {
        r = ioctl(fd, req, arg);
    } while (r < 0 && errno == EINTR);
    return r;
}

/* Y16 W×H on the output queue, FEED_BUFFERS mmap buffers, streaming. */
static fc_result open_output(struct camera_feed *f, const char *node, char *err, size_t errlen)
{
    f->fd = open(node, O_RDWR | O_CLOEXEC);
    if (f->fd < 0) {
        return fail_errno(err, errlen, node, "open");
    }
    struct v4l2_format fmt = {.type = V4L2_BUF_TYPE_VIDEO_OUTPUT};
    fmt.fmt.pix = (struct v4l2_pix_format){.width = f->width,
                                           .height = f->height,
                                           .pixelformat = V4L2_PIX_FMT_Y16,
                                           .field = V4L2_FIELD_NONE,
                                           .bytesperline = 2 * f->width,
                                           .sizeimage = 2 * f->width * f->height};
    if (xioctl(f->fd, VIDIOC_S_FMT, &fmt) < 0) {
        return fail_errno(err, errlen, node, "VIDIOC_S_FMT (Y16 output)");
    }
    if (fmt.fmt.pix.pixelformat != V4L2_PIX_FMT_Y16 || fmt.fmt.pix.width != f->width ||
        fmt.fmt.pix.height != f->height || fmt.fmt.pix.bytesperline != 2 * f->width) {
        return fail(err, errlen, FC_ERR_UNSUPPORTED, "%s: the driver changed the Y16 %ux%u output format", node,
                    f->width, f->height);
    }
    struct v4l2_requestbuffers req = {
        .count = FEED_BUFFERS, .type = V4L2_BUF_TYPE_VIDEO_OUTPUT, .memory = V4L2_MEMORY_MMAP};
    if (xioctl(f->fd, VIDIOC_REQBUFS, &req) < 0) {
        return fail_errno(err, errlen, node, "VIDIOC_REQBUFS (output, mmap)");
    }
    if (req.count < FEED_BUFFERS) {
        return fail(err, errlen, FC_ERR_NO_SPACE, "%s: the driver gave %u output buffers, %u needed", node, req.count,
                    (unsigned)FEED_BUFFERS);
    }
    for (uint32_t i = 0; i < FEED_BUFFERS; i++) {
        struct v4l2_buffer b = {.index = i, .type = V4L2_BUF_TYPE_VIDEO_OUTPUT, .memory = V4L2_MEMORY_MMAP};
        if (xioctl(f->fd, VIDIOC_QUERYBUF, &b) < 0) {
            return fail_errno(err, errlen, node, "VIDIOC_QUERYBUF");
        }
        if (b.length < fmt.fmt.pix.sizeimage) {
            return fail(err, errlen, FC_ERR_FORMAT, "%s: output buffer %u has %u bytes, a frame %u", node, i, b.length,
                        fmt.fmt.pix.sizeimage);
        }
        void *p = mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, f->fd, b.m.offset);
        if (p == MAP_FAILED) {
            return fail_errno(err, errlen, node, "mmap");
        }
        f->map[i] = p;
        f->map_len[i] = b.length;
    }
    int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    if (xioctl(f->fd, VIDIOC_STREAMON, &type) < 0) {
        return fail_errno(err, errlen, node, "VIDIOC_STREAMON (output)");
    }
    return FC_OK;
}

/* One frame out: into a free buffer (the first FEED_BUFFERS in turn, then each one the driver gives back), stamped
 * with the pulse's falling edge — the end of the exposure, the instant V4L2_BUF_FLAG_TSTAMP_SRC_EOF names. */
static fc_result write_frame(struct camera_feed *f, const fc_camera_frame *fr, char *err, size_t errlen)
{
    if (fr->sample != FC_SAMPLE_U16 || fr->width != f->width || fr->height != f->height || fr->info.trigger_index < 0) {
        return fail(err, errlen, FC_ERR_FORMAT, "the simulated camera delivered a frame not of a trigger pulse");
    }
    struct fcsim_trigger_pulse p;
    if (fcsim_trigger_log(f->sim, (uint64_t)fr->info.trigger_index, &p, 1) != 1 || p.end_us == 0) {
        return fail(err, errlen, FC_ERR_STATE, "trigger pulse %lld is not in the controller's log",
                    (long long)fr->info.trigger_index);
    }
    uint64_t end_ns = 0;
    if (fcsim_monotonic_ns(f->sim, p.end_us, &end_ns) != FC_OK) {
        return fail(err, errlen, FC_ERR_STATE, "the simulated controller does not run in real time");
    }
    struct v4l2_buffer b = {.type = V4L2_BUF_TYPE_VIDEO_OUTPUT, .memory = V4L2_MEMORY_MMAP};
    if (f->written < FEED_BUFFERS) {
        b.index = (uint32_t)f->written;
    } else if (xioctl(f->fd, VIDIOC_DQBUF, &b) < 0 || b.index >= FEED_BUFFERS) {
        return fail(err, errlen, FC_ERR_IO, "VIDIOC_DQBUF (output): %s", strerror(errno));
    }
    const size_t row = 2u * f->width;
    for (uint32_t y = 0; y < f->height; y++) {
        memcpy((uint8_t *)f->map[b.index] + y * row, (const uint8_t *)fr->data + y * fr->stride, row);
    }
    b.bytesused = (uint32_t)(row * f->height);
    b.field = V4L2_FIELD_NONE;
    b.flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF;
    b.timestamp.tv_sec = (time_t)(end_ns / 1000000000u);
    b.timestamp.tv_usec = (suseconds_t)(end_ns % 1000000000u / 1000u);
    if (xioctl(f->fd, VIDIOC_QBUF, &b) < 0) {
        return fail(err, errlen, FC_ERR_IO, "VIDIOC_QBUF (output): %s", strerror(errno));
    }
    f->written++;
    return FC_OK;
}

static bool stopping(struct camera_feed *f)
{
    pthread_mutex_lock(&f->mu);
    const bool s = f->stop;
    pthread_mutex_unlock(&f->mu);
    return s;
}

static void *feed_main(void *arg)
{
    struct camera_feed *f = arg;
    char err[sizeof f->err] = "";
    fc_result rc = FC_OK;
    while (rc == FC_OK && !stopping(f)) {
        fc_camera_frame fr;
        rc = fc_camera_dequeue(f->cam, DEQUEUE_MS, &fr);
        if (rc == FC_ERR_TIMEOUT) {
            rc = FC_OK;
            continue;
        }
        if (rc != FC_OK) {
            snprintf(err, sizeof err, "camera: %s", fc_camera_last_error(f->cam));
            break;
        }
        if (fr.info.dropped_before) { /* a pulse that found every buffer held: the loopback's reader misses it too */
            fprintf(stderr, "filtercam-sim-gadget: camera: %u pulse(s) found no buffer\n", fr.info.dropped_before);
        }
        rc = write_frame(f, &fr, err, sizeof err);
        const fc_result rel = fc_camera_release(f->cam, &fr);
        if (rc == FC_OK && rel != FC_OK) {
            rc = rel;
            snprintf(err, sizeof err, "camera: %s", fc_camera_last_error(f->cam));
        }
    }
    if (rc != FC_OK) {
        fprintf(stderr, "filtercam-sim-gadget: camera feed stopped: %s\n", err);
    }
    pthread_mutex_lock(&f->mu);
    f->rc = rc;
    snprintf(f->err, sizeof f->err, "%s", err);
    pthread_mutex_unlock(&f->mu);
    return NULL;
}

static void feed_free(struct camera_feed *f)
{
    for (int i = 0; i < FEED_BUFFERS; i++) {
        if (f->map[i]) {
            munmap(f->map[i], f->map_len[i]);
        }
    }
    if (f->fd >= 0) {
        close(f->fd);
    }
    if (f->cam) {
        fc_camera_close(f->cam);
    }
    pthread_mutex_destroy(&f->mu);
    free(f);
}

fc_result camera_feed_start(struct fcsim *sim, const char *node, const char *options, const double centre_mm[2],
                            struct camera_feed **out, char *err, size_t errlen)
{
    *out = NULL;
    fc_sim_camera_config cfg;
    fc_result rc = fc_sim_camera_config_default(&cfg);
    if (rc == FC_OK) {
        rc = fc_sim_camera_config_parse(options, &cfg, err, errlen);
    }
    if (rc != FC_OK) {
        return rc;
    }
    if (cfg.sensor.adc_bits != 16) {
        return fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                    "the camera's sensor must have bits=16 (the node carries Y16)");
    }
    cfg.scene.origin_mm[0] = -centre_mm[0];
    cfg.scene.origin_mm[1] = -centre_mm[1];
    struct camera_feed *f = calloc(1, sizeof *f);
    if (!f || pthread_mutex_init(&f->mu, NULL) != 0) {
        free(f);
        return fail(err, errlen, FC_ERR_NO_MEMORY, "out of memory");
    }
    f->sim = sim;
    f->fd = -1;
    f->width = (uint32_t)cfg.sensor.width;
    f->height = (uint32_t)cfg.sensor.height;
    rc = fc_camera_open_sim(sim, &cfg, &f->cam, err, errlen);
    if (rc == FC_OK) {
        fc_camera_config cc;
        fc_camera_config_init(&cc);
        cc.trigger = FC_TRIGGER_PULSE_WIDTH; /* wired to the trigger line: the pulse is the exposure */
        cc.buffers = FEED_BUFFERS;
        fc_camera_config applied;
        rc = fc_camera_configure(f->cam, &cc, &applied);
        if (rc == FC_OK) {
            rc = fc_camera_start(f->cam);
        }
        if (rc != FC_OK) {
            fail(err, errlen, rc, "camera: %s", fc_camera_last_error(f->cam));
        }
    }
    if (rc == FC_OK) {
        rc = open_output(f, node, err, errlen);
    }
    if (rc == FC_OK && pthread_create(&f->thread, NULL, feed_main, f) != 0) {
        rc = fail(err, errlen, FC_ERR_NO_MEMORY, "cannot start the camera feed thread");
    }
    if (rc != FC_OK) {
        feed_free(f);
        return rc;
    }
    f->running = true;
    *out = f;
    return FC_OK;
}

fc_result camera_feed_stop(struct camera_feed *f, char *err, size_t errlen)
{
    if (!f) {
        return FC_OK;
    }
    pthread_mutex_lock(&f->mu);
    f->stop = true;
    pthread_mutex_unlock(&f->mu);
    if (f->running) {
        pthread_join(f->thread, NULL);
    }
    const fc_result rc = f->rc;
    if (rc != FC_OK) {
        fail(err, errlen, rc, "%s", f->err);
    }
    feed_free(f);
    return rc;
}
