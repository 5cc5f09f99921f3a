/* The V4L2 backend's streaming: mmap buffers, queueing, dequeue with sequence-gap drop detection, unpacking.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "../format.h"
#include "v4l2_internal.h"

static v4l2_cam *impl(fc_camera *cam)
{
    return (v4l2_cam *)cam->impl;
}

/* A capture mmap buffer descriptor for slot `index`. */
static struct v4l2_buffer buffer_of(uint32_t index)
{
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.index = index;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    return b;
}

void v4l2_buffers_free(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    for (uint32_t i = 0; i < v->nslots; i++) {
        if (v->slots[i].map) {
            v->sys->munmap(v->slots[i].map, v->slots[i].length);
        }
        free(v->slots[i].unpacked);
    }
    free(v->slots);
    v->slots = NULL;
    if (v->nslots > 0 && !v->gone) {
        struct v4l2_requestbuffers rb = {.count = 0, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
        v4l2_xioctl(v, VIDIOC_REQBUFS, &rb); /* frees the driver's buffers; nothing to do if it fails */
    }
    v->nslots = 0;
}

fc_result v4l2_buffers_alloc(fc_camera *cam, uint32_t count, uint32_t *got)
{
    v4l2_cam *v = impl(cam);
    struct v4l2_requestbuffers rb = {.count = count, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
    if (v4l2_xioctl(v, VIDIOC_REQBUFS, &rb) < 0) {
        return v4l2_fail_errno(cam, errno, "VIDIOC_REQBUFS");
    }
    if (rb.count < 1) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "the driver granted no buffers");
    }
    v->slots = calloc(rb.count, sizeof *v->slots);
    if (!v->slots) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory");
    }
    v->nslots = rb.count;
    const int packed = v->fmt.packing == FC_PACKING_MIPI;
    for (uint32_t i = 0; i < rb.count; i++) {
        struct v4l2_buffer b = buffer_of(i);
        if (v4l2_xioctl(v, VIDIOC_QUERYBUF, &b) < 0) {
            fc_result rc = v4l2_fail_errno(cam, errno, "VIDIOC_QUERYBUF");
            v4l2_buffers_free(cam);
            return rc;
        }
        void *p = v->sys->mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, v->fd, b.m.offset);
        if (p == MAP_FAILED || b.length < (size_t)v->bytesperline * v->height) {
            fc_result rc = p == MAP_FAILED ? v4l2_fail_errno(cam, errno, "mmap of a capture buffer")
                                           : fc_camera_fail(cam, FC_ERR_DEVICE,
                                                            "buffer %u holds %u bytes, less than "
                                                            "one frame",
                                                            i, b.length);
            if (p != MAP_FAILED) {
                v->sys->munmap(p, b.length);
            }
            v4l2_buffers_free(cam);
            return rc;
        }
        v->slots[i].map = p;
        v->slots[i].length = b.length;
        if (packed && !(v->slots[i].unpacked = malloc((size_t)v->width * v->height * sizeof(uint16_t)))) {
            v4l2_buffers_free(cam);
            return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory for the unpacked frames");
        }
    }
    *got = rb.count;
    return FC_OK;
}

static fc_result queue_slot(fc_camera *cam, uint32_t i)
{
    v4l2_cam *v = impl(cam);
    struct v4l2_buffer b = buffer_of(i);
    if (v4l2_xioctl(v, VIDIOC_QBUF, &b) < 0) {
        if (errno == ENODEV) {
            v->gone = 1;
        }
        return v4l2_fail_errno(cam, errno, "VIDIOC_QBUF");
    }
    v->slots[i].queued = 1;
    v->slots[i].stale = 0;
    return FC_OK;
}

void v4l2_mark_in_flight_stale(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    pthread_mutex_lock(&v->lock);
    for (uint32_t i = 0; i < v->nslots; i++) {
        v->slots[i].stale = v->slots[i].queued;
    }
    pthread_mutex_unlock(&v->lock);
}

fc_result v4l2_start(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    if (v->gone) {
        return v4l2_fail_errno(cam, ENODEV, "start");
    }
    /* Drain a stale wake-up. */
    uint64_t junk;
    while (read(v->wake_fd, &junk, sizeof junk) > 0) {
    }
    pthread_mutex_lock(&v->lock);
    fc_result rc = FC_OK;
    for (uint32_t i = 0; i < v->nslots && rc == FC_OK; i++) {
        if (!v->slots[i].held && !v->slots[i].queued) {
            rc = queue_slot(cam, i);
        }
    }
    if (rc == FC_OK) {
        int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (v4l2_xioctl(v, VIDIOC_STREAMON, &type) < 0) {
            rc = v4l2_fail_errno(cam, errno, "VIDIOC_STREAMON");
        } else {
            v->streaming = 1;
            v->last_seq = -1; /* the driver restarts its sequence numbers with each STREAMON */
            v->discarded = 0;
        }
    }
    pthread_mutex_unlock(&v->lock);
    return rc;
}

fc_result v4l2_stop(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    pthread_mutex_lock(&v->lock);
    fc_result rc = FC_OK;
    if (v->streaming && !v->gone) {
        int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (v4l2_xioctl(v, VIDIOC_STREAMOFF, &type) < 0) {
            rc = v4l2_fail_errno(cam, errno, "VIDIOC_STREAMOFF");
        }
    }
    /* STREAMOFF returns every queued buffer (a frame being filled is discarded); held ones stay the caller's. */
    for (uint32_t i = 0; i < v->nslots; i++) {
        v->slots[i].queued = 0;
    }
    v->streaming = 0;
    pthread_mutex_unlock(&v->lock);
    return rc;
}

/* Extend the driver's 32-bit sequence to 64 bits relative to the last one seen. */
static int64_t extend_sequence(int64_t last, uint32_t seq)
{
    if (last < 0) {
        return seq;
    }
    return last + 1 + (int64_t)(int32_t)(seq - (uint32_t)(last + 1));
}

/* The frames lost in the sequence gap before buffer b; its sequence (extended to 64 bits, renumbered if the driver
 * did not advance it: fc_camera_sequence_step) becomes the last. */
static uint32_t sequence_gap(v4l2_cam *v, const struct v4l2_buffer *b, int64_t *seq_out, uint32_t *renumbered)
{
    return fc_camera_sequence_step(&v->last_seq, extend_sequence(v->last_seq, b->sequence), seq_out, renumbered);
}

static void fill_frame(fc_camera *cam, const struct v4l2_buffer *b, fc_camera_frame *out)
{
    v4l2_cam *v = impl(cam);
    v4l2_slot *s = &v->slots[b->index];
    int64_t seq = 0;
    out->info.dropped_before = sequence_gap(v, b, &seq, &out->info.renumbered) + v->discarded; /* lost, or stale */
    v->discarded = 0;
    out->info.sequence = (uint64_t)seq;
    const size_t needed = (size_t)v->bytesperline * (v->height - 1) + fc_format_min_stride(&v->fmt, v->width);
    out->info.error = (b->flags & V4L2_BUF_FLAG_ERROR) || b->bytesused < needed;
    const uint32_t ts_type = b->flags & V4L2_BUF_FLAG_TIMESTAMP_MASK;
    if (ts_type == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC ||
        (v->clock_monotonic && ts_type == V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN)) {
        out->info.timestamp_ns = (int64_t)b->timestamp.tv_sec * 1000000000 + (int64_t)b->timestamp.tv_usec * 1000;
        out->info.timestamp_eof = (b->flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_EOF;
    } else {
        /* The driver does not say its clock is CLOCK_MONOTONIC (and no clock= option does): the dequeue time is the
         * best bound there is. */
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        out->info.timestamp_ns = (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
        out->info.timestamp_eof = 1;
    }
    out->info.exposure_known = (uint32_t)v->exposure_known;
    out->info.exposure_us = v->exposure_applied_us;
    out->info.gain = v->gain_applied;
    out->info.gain_raw = v->gain_raw;
    out->info.black_level = v->black_level;
    out->info.bits = v->fmt.bits;
    out->info.white_level = (uint32_t)((1u << v->fmt.bits) - 1u);
    out->width = v->width;
    out->height = v->height;
    out->sample = v->fmt.sample;
    out->format = v->fmt;
    out->format.width_min = out->format.width_max = v->width;
    out->format.height_min = out->format.height_max = v->height;
    out->slot = b->index;
    if (v->fmt.packing == FC_PACKING_MIPI) {
        for (uint32_t y = 0; y < v->height; y++) {
            fc_unpack_mipi_row(v->fmt.bits, s->map + (size_t)y * v->bytesperline, s->unpacked + (size_t)y * v->width,
                               v->width);
        }
        out->data = s->unpacked;
        out->stride = (size_t)v->width * sizeof(uint16_t);
        out->zero_copy = 0;
    } else {
        out->data = s->map;
        out->stride = v->bytesperline;
        out->zero_copy = 1;
    }
    out->bytes = out->stride * (v->height - 1) + (size_t)v->width * fc_format_sample_bytes(&v->fmt);
}

static fc_result gone(fc_camera *cam)
{
    impl(cam)->gone = 1;
    return v4l2_fail_errno(cam, ENODEV, "while streaming");
}

fc_result v4l2_dequeue(fc_camera *cam, int timeout_ms, fc_camera_frame *out)
{
    v4l2_cam *v = impl(cam);
    if (v->gone) {
        return gone(cam);
    }
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        struct v4l2_buffer b = buffer_of(0);
        pthread_mutex_lock(&v->lock);
        int r = v4l2_xioctl(v, VIDIOC_DQBUF, &b);
        int err = errno;
        if (r == 0 && b.index < v->nslots && v->slots[b.index].stale) {
            /* Exposed (in part) before the last control change: not this configuration's frame. Back to the
             * driver, and reported with the next delivered frame. */
            int64_t seq = 0;
            uint32_t renumbered = 0;
            v->discarded += sequence_gap(v, &b, &seq, &renumbered) + 1;
            v->slots[b.index].queued = 0;
            fc_result rc = queue_slot(cam, b.index);
            pthread_mutex_unlock(&v->lock);
            if (rc != FC_OK) {
                return v->gone ? gone(cam) : rc;
            }
            continue;
        }
        if (r == 0 && b.index < v->nslots) {
            v->slots[b.index].queued = 0;
            v->slots[b.index].held = 1;
            fill_frame(cam, &b, out);
            pthread_mutex_unlock(&v->lock);
            return FC_OK;
        }
        pthread_mutex_unlock(&v->lock);
        if (r == 0) {
            return fc_camera_fail(cam, FC_ERR_DEVICE, "the driver returned buffer %u of %u", b.index, v->nslots);
        }
        if (err == ENODEV || err == ENXIO) {
            return gone(cam);
        }
        if (err == EINVAL && !v->streaming) {
            return fc_camera_fail(cam, FC_ERR_STATE, "stopped while waiting for a frame");
        }
        if (err != EAGAIN) {
            return v4l2_fail_errno(cam, err, "VIDIOC_DQBUF");
        }
        int wait_ms = -1;
        if (timeout_ms >= 0) {
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            const int64_t spent = (now.tv_sec - t0.tv_sec) * 1000 + (now.tv_nsec - t0.tv_nsec) / 1000000;
            if (spent >= timeout_ms) {
                return fc_camera_fail(cam, FC_ERR_TIMEOUT, "no frame within %d ms%s", timeout_ms,
                                      v->trigger != FC_TRIGGER_FREE_RUN ? " (is the trigger being fired?)" : "");
            }
            wait_ms = timeout_ms - (int)spent;
        }
        struct pollfd p[2] = {{.fd = v->fd, .events = POLLIN | POLLPRI}, {.fd = v->wake_fd, .events = POLLIN}};
        int n = v->sys->poll(p, 2, wait_ms);
        if (n < 0 && errno != EINTR) {
            return v4l2_fail_errno(cam, errno, "poll");
        }
        if (n > 0 && (p[1].revents & POLLIN)) {
            uint64_t count;
            while (read(v->wake_fd, &count, sizeof count) > 0) {
            }
            return fc_camera_fail(cam, FC_ERR_INTERRUPTED, "interrupted while waiting for a frame");
        }
        /* POLLERR without a buffer: the queue is empty (all held) or the device went away; DQBUF tells which. */
        if (n > 0 && (p[0].revents & (POLLERR | POLLHUP)) && !(p[0].revents & POLLIN)) {
            pthread_mutex_lock(&v->lock);
            int queued = 0;
            for (uint32_t i = 0; i < v->nslots; i++) {
                queued += v->slots[i].queued;
            }
            pthread_mutex_unlock(&v->lock);
            if (queued == 0) {
                return fc_camera_fail(cam, FC_ERR_STATE,
                                      "every buffer is held by the caller: release frames "
                                      "before waiting for more");
            }
            struct v4l2_buffer probe = buffer_of(0);
            if (v4l2_xioctl(v, VIDIOC_QUERYBUF, &probe) < 0 && (errno == ENODEV || errno == ENXIO)) {
                return gone(cam);
            }
        }
    }
}

fc_result v4l2_release(fc_camera *cam, uint32_t slot)
{
    v4l2_cam *v = impl(cam);
    pthread_mutex_lock(&v->lock);
    fc_result rc = FC_OK;
    if (slot >= v->nslots || !v->slots[slot].held) {
        rc = fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "buffer %u is not held by the caller", slot);
    } else {
        v->slots[slot].held = 0;
        /* A camera that went away just gets its buffer back. */
        if (v->streaming && !v->gone && queue_slot(cam, slot) != FC_OK && !v->gone) {
            rc = FC_ERR_IO;
        }
    }
    pthread_mutex_unlock(&v->lock);
    return rc;
}

void v4l2_interrupt(fc_camera *cam)
{
    const uint64_t one = 1;
    ssize_t w = write(impl(cam)->wake_fd, &one, sizeof one);
    (void)w; /* a full counter means a wake-up is already pending */
}
