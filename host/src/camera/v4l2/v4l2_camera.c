/* The V4L2 backend: open a capture node, enumerate its raw formats and sizes, negotiate a format.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include "../format.h"
#include "v4l2_internal.h"

static v4l2_cam *impl(fc_camera *cam)
{
    return (v4l2_cam *)cam->impl;
}

static void v4l2_destroy(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    if (!v) {
        return;
    }
    v4l2_buffers_free(cam);
    if (v->fd >= 0) {
        v->sys->close(v->fd);
    }
    if (v->wake_fd >= 0) {
        close(v->wake_fd);
    }
    pthread_mutex_destroy(&v->lock);
    free(v);
    cam->impl = NULL;
}

/* Append one fc_camera_format entry per discrete size, or one with the stepwise range. */
static void add_sizes(v4l2_cam *v, const fc_camera_format *base, fc_camera_format *out, size_t cap, size_t *n)
{
    struct v4l2_frmsizeenum fs;
    for (uint32_t i = 0;; i++) {
        memset(&fs, 0, sizeof fs);
        fs.index = i;
        fs.pixel_format = base->fourcc;
        if (v4l2_xioctl(v, VIDIOC_ENUM_FRAMESIZES, &fs) < 0) {
            if (i > 0) {
                return;
            }
            break; /* no size enumeration: fall back to the current format's size below */
        }
        fc_camera_format f = *base;
        if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
            f.width_min = f.width_max = fs.discrete.width;
            f.height_min = f.height_max = fs.discrete.height;
        } else {
            f.width_min = fs.stepwise.min_width;
            f.width_max = fs.stepwise.max_width;
            f.width_step = fs.type == V4L2_FRMSIZE_TYPE_CONTINUOUS ? 1 : fs.stepwise.step_width;
            f.height_min = fs.stepwise.min_height;
            f.height_max = fs.stepwise.max_height;
            f.height_step = fs.type == V4L2_FRMSIZE_TYPE_CONTINUOUS ? 1 : fs.stepwise.step_height;
        }
        if (*n < cap) {
            out[*n] = f;
        }
        (*n)++;
        if (fs.type != V4L2_FRMSIZE_TYPE_DISCRETE) {
            return;
        }
    }
    struct v4l2_format cur;
    memset(&cur, 0, sizeof cur);
    cur.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (v4l2_xioctl(v, VIDIOC_G_FMT, &cur) < 0) {
        return;
    }
    fc_camera_format f = *base;
    f.width_min = f.width_max = cur.fmt.pix.width;
    f.height_min = f.height_max = cur.fmt.pix.height;
    if (*n < cap) {
        out[*n] = f;
    }
    (*n)++;
}

static fc_result v4l2_formats(fc_camera *cam, fc_camera_format *out, size_t cap, size_t *count)
{
    v4l2_cam *v = impl(cam);
    size_t n = 0;
    struct v4l2_fmtdesc d;
    for (uint32_t i = 0;; i++) {
        memset(&d, 0, sizeof d);
        d.index = i;
        d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (v4l2_xioctl(v, VIDIOC_ENUM_FMT, &d) < 0) {
            if (errno == EINVAL) {
                break;
            }
            return v4l2_fail_errno(cam, errno, "VIDIOC_ENUM_FMT");
        }
        fc_camera_format base;
        if (fc_format_lookup(d.pixelformat, &base) != 0 || base.packing == FC_PACKING_FLOAT) {
            continue;
        }
        add_sizes(v, &base, out, cap, &n);
    }
    *count = n;
    return FC_OK;
}

/* The formats the device offers that are not raw, for the message of an unsupported format. */
static void offered_names(fc_camera *cam, char *buf, size_t len)
{
    v4l2_cam *v = impl(cam);
    size_t used = 0;
    buf[0] = '\0';
    struct v4l2_fmtdesc d;
    for (uint32_t i = 0; used + 8 < len; i++) {
        memset(&d, 0, sizeof d);
        d.index = i;
        d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (v4l2_xioctl(v, VIDIOC_ENUM_FMT, &d) < 0) {
            break;
        }
        char name[8];
        fc_fourcc_name(d.pixelformat, name);
        int w = snprintf(buf + used, len - used, "%s%s", used ? ", " : "", name);
        if (w < 0) {
            break;
        }
        used += (size_t)w;
    }
    if (!buf[0]) {
        snprintf(buf, len, "none");
    }
}

static int size_fits(const fc_camera_format *f, uint32_t w, uint32_t h)
{
    if (w < f->width_min || w > f->width_max || h < f->height_min || h > f->height_max) {
        return 0;
    }
    if (f->width_step > 1 && (w - f->width_min) % f->width_step) {
        return 0;
    }
    if (f->height_step > 1 && (h - f->height_min) % f->height_step) {
        return 0;
    }
    return 1;
}

/* Pick the format entry matching cfg (fourcc 0: the first raw format; size 0: the largest of that format). */
static fc_result choose_format(fc_camera *cam, const fc_camera_config *cfg, fc_camera_format *fmt, uint32_t *w,
                               uint32_t *h)
{
    fc_camera_format all[128];
    size_t n = 0;
    fc_result rc = v4l2_formats(cam, all, 128, &n);
    if (rc != FC_OK) {
        return rc;
    }
    if (n > 128) {
        n = 128;
    }
    char offered[256];
    if (n == 0) {
        offered_names(cam, offered, sizeof offered);
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "offers no raw format (it offers: %s); a measurement needs raw "
                              "sensor data: use a camera or driver mode with GREY/Y10/Y12/Y16 "
                              "or Bayer output",
                              offered);
    }
    const uint32_t fourcc = cfg->fourcc ? cfg->fourcc : all[0].fourcc;
    int found = 0;
    uint64_t best_area = 0;
    for (size_t i = 0; i < n; i++) {
        if (all[i].fourcc != fourcc) {
            continue;
        }
        found = 1;
        if (cfg->width || cfg->height) {
            if (size_fits(&all[i], cfg->width, cfg->height)) {
                *fmt = all[i];
                *w = cfg->width;
                *h = cfg->height;
                return FC_OK;
            }
        } else if ((uint64_t)all[i].width_max * all[i].height_max > best_area) {
            best_area = (uint64_t)all[i].width_max * all[i].height_max;
            *fmt = all[i];
            *w = all[i].width_max;
            *h = all[i].height_max;
        }
    }
    char name[8];
    fc_fourcc_name(fourcc, name);
    if (!found) {
        size_t used = 0;
        offered[0] = '\0';
        for (size_t i = 0; i < n && used + 12 < sizeof offered; i++) {
            if (i > 0 && all[i].fourcc == all[i - 1].fourcc) {
                continue;
            }
            int wr = snprintf(offered + used, sizeof offered - used, "%s%s", used ? ", " : "", all[i].name);
            if (wr > 0) {
                used += (size_t)wr;
            }
        }
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "format %s is not offered; raw formats offered: %s", name,
                              offered);
    }
    if (cfg->width || cfg->height) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "size %ux%u is not offered in %s; `filtercam camera info %s` "
                              "lists the sizes",
                              cfg->width, cfg->height, name, cam->desc.uri);
    }
    return FC_OK;
}

static fc_result v4l2_configure(fc_camera *cam, const fc_camera_config *cfg, fc_camera_config *applied)
{
    v4l2_cam *v = impl(cam);
    if (v->gone) {
        return v4l2_fail_errno(cam, ENODEV, "configure");
    }
    fc_camera_format fmt;
    uint32_t w = 0, h = 0;
    fc_result rc = choose_format(cam, cfg, &fmt, &w, &h);
    if (rc != FC_OK) {
        return rc;
    }
    if (w % fc_format_group(&fmt) != 0) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "width %u is not a multiple of %u, as %s packing needs", w,
                              fc_format_group(&fmt), fmt.name);
    }
    v4l2_buffers_free(cam);
    struct v4l2_format f;
    memset(&f, 0, sizeof f);
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = w;
    f.fmt.pix.height = h;
    f.fmt.pix.pixelformat = fmt.fourcc;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (v4l2_xioctl(v, VIDIOC_S_FMT, &f) < 0) {
        return v4l2_fail_errno(cam, errno, "VIDIOC_S_FMT");
    }
    if (f.fmt.pix.pixelformat != fmt.fourcc || f.fmt.pix.width != w || f.fmt.pix.height != h) {
        char got[8];
        fc_fourcc_name(f.fmt.pix.pixelformat, got);
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "the driver changed %s %ux%u into %s %ux%u: choose a format "
                              "and size from `filtercam camera info`",
                              fmt.name, w, h, got, f.fmt.pix.width, f.fmt.pix.height);
    }
    const size_t min_stride = fc_format_min_stride(&fmt, w);
    v->bytesperline = f.fmt.pix.bytesperline ? f.fmt.pix.bytesperline : (uint32_t)min_stride;
    if (v->bytesperline < min_stride || f.fmt.pix.sizeimage < (size_t)v->bytesperline * h) {
        return fc_camera_fail(cam, FC_ERR_DEVICE,
                              "the driver reports %u bytes per line and %u per image, too few "
                              "for %s %ux%u",
                              v->bytesperline, f.fmt.pix.sizeimage, fmt.name, w, h);
    }
    v->fmt = fmt;
    v->width = w;
    v->height = h;

    if ((rc = v4l2_controls_discover(cam)) != FC_OK) {
        return rc;
    }
    if ((rc = v4l2_auto_off(cam)) != FC_OK) {
        return rc;
    }
    if ((rc = v4l2_set_trigger(cam, cfg->trigger)) != FC_OK) {
        return rc;
    }
    if ((rc = v4l2_set_exposure(cam, cfg->exposure_us)) != FC_OK) {
        return rc;
    }
    if ((rc = v4l2_set_gain(cam, cfg->gain)) != FC_OK) {
        return rc;
    }
    uint32_t got = 0;
    if ((rc = v4l2_buffers_alloc(cam, cfg->buffers, &got)) != FC_OK) {
        return rc;
    }
    applied->fourcc = fmt.fourcc;
    applied->width = w;
    applied->height = h;
    applied->buffers = got;
    applied->exposure_us = v->exposure_applied_us;
    applied->gain = v->gain_applied;
    return FC_OK;
}

static fc_result v4l2_ranges(fc_camera *cam, fc_camera_ranges *out)
{
    if (impl(cam)->exposure_kind == V4L2_EXPOSURE_NONE) {
        fc_result rc = v4l2_controls_discover(cam);
        if (rc != FC_OK) {
            return rc;
        }
    }
    return v4l2_controls_ranges(cam, out);
}

static const fc_camera_ops k_v4l2_ops = {
    .destroy = v4l2_destroy,
    .formats = v4l2_formats,
    .ranges = v4l2_ranges,
    .configure = v4l2_configure,
    .set_exposure = v4l2_set_exposure,
    .set_gain = v4l2_set_gain,
    .set_trigger = v4l2_set_trigger,
    .start = v4l2_start,
    .stop = v4l2_stop,
    .dequeue = v4l2_dequeue,
    .release = v4l2_release,
    .interrupt = v4l2_interrupt,
    .attach = NULL,
};

static fc_result parse_option(fc_camera *cam, const char *key, const char *value, void *ctx)
{
    v4l2_cam *v = ctx;
    if (strcmp(key, "line_us") == 0) {
        return fc_camera_option_double(cam, key, value, &v->line_us_option);
    }
    if (strcmp(key, "gain_unity") == 0) {
        return fc_camera_option_double(cam, key, value, &v->gain_unity);
    }
    if (strcmp(key, "gain_db") == 0) {
        return fc_camera_option_double(cam, key, value, &v->gain_db_step);
    }
    if (strcmp(key, "black") == 0) {
        return fc_camera_option_double(cam, key, value, &v->black_level);
    }
    if (strcmp(key, "pulse_offset_us") == 0) {
        return fc_camera_option_double(cam, key, value, &v->pulse_offset_us);
    }
    if (strcmp(key, "clock") == 0) {
        if (strcmp(value, "monotonic") != 0) {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "v4l2 option clock must be 'monotonic', got '%s'",
                                  value);
        }
        v->clock_monotonic = 1;
        return FC_OK;
    }
    if (strcmp(key, "trigger_param") == 0) {
        if (strlen(value) >= sizeof v->trigger_param) {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "trigger_param path is too long");
        }
        snprintf(v->trigger_param, sizeof v->trigger_param, "%s", value);
        return FC_OK;
    }
    return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                          "unknown v4l2 option '%s' (known: line_us, gain_unity, "
                          "gain_db, black, trigger_param, pulse_offset_us, clock)",
                          key);
}

static fc_result open_with(fc_camera *cam, const char *rest, const fc_v4l2_sys *sys)
{
    v4l2_cam *v = calloc(1, sizeof *v);
    if (!v) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory");
    }
    v->sys = sys;
    v->fd = v->wake_fd = -1;
    v->last_seq = -1;
    v->gain_applied = 1.0;
    if (pthread_mutex_init(&v->lock, NULL) != 0) {
        free(v);
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "cannot create a mutex");
    }
    cam->ops = &k_v4l2_ops;
    cam->impl = v;
    const char *q = strchr(rest, '?');
    size_t plen = q ? (size_t)(q - rest) : strlen(rest);
    if (plen == 0 || plen >= sizeof v->path || rest[0] != '/') {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "write the device path after v4l2:, e.g. v4l2:/dev/video0");
    }
    memcpy(v->path, rest, plen);
    v->path[plen] = '\0';
    fc_result rc = fc_camera_parse_options(cam, q ? q + 1 : NULL, parse_option, v);
    if (rc != FC_OK) {
        return rc;
    }
    v->wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (v->wake_fd < 0) {
        return v4l2_fail_errno(cam, errno, "eventfd");
    }
    v->fd = sys->open(v->path, O_RDWR | O_NONBLOCK);
    if (v->fd < 0) {
        return v4l2_fail_errno(cam, errno, v->path);
    }
    struct v4l2_capability cap;
    memset(&cap, 0, sizeof cap);
    if (v4l2_xioctl(v, VIDIOC_QUERYCAP, &cap) < 0) {
        if (errno == ENOTTY) {
            return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "%s is not a V4L2 device", v->path);
        }
        return v4l2_fail_errno(cam, errno, "VIDIOC_QUERYCAP");
    }
    const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
        const char *hint = (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE)
                               ? "it only offers the multi-planar API, which this backend does not use; open it "
                                 "through libcamera: instead"
                               : "it is not a video capture node (a metadata or output node?); try another /dev/videoN";
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "%s: %s", v->path, hint);
    }
    if (!(caps & V4L2_CAP_STREAMING)) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "%s does not support streaming I/O (mmap)", v->path);
    }
    snprintf(cam->desc.name, sizeof cam->desc.name, "%.*s", (int)sizeof cap.card, (const char *)cap.card);
    snprintf(cam->desc.driver, sizeof cam->desc.driver, "%.*s", (int)sizeof cap.driver, (const char *)cap.driver);
    snprintf(cam->desc.bus, sizeof cam->desc.bus, "%.*s", (int)sizeof cap.bus_info, (const char *)cap.bus_info);
    return FC_OK;
}

fc_result fc_camera_v4l2_open(fc_camera *cam, const char *rest)
{
    return open_with(cam, rest, &fc_v4l2_sys_kernel);
}

fc_result fc_camera_open_v4l2_sys(const char *uri, const fc_v4l2_sys *sys, fc_camera **out, char *err, size_t errlen)
{
    if (!uri || !sys || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    if (strncmp(uri, "v4l2:", 5) != 0 || strlen(uri) >= FC_CAMERA_URI_MAX) {
        fc_camera_copy_err(err, errlen, "not a v4l2: URI");
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_camera *cam = fc_camera_new(NULL, FC_CAMERA_V4L2, uri);
    if (!cam) {
        return FC_ERR_NO_MEMORY;
    }
    fc_result rc = open_with(cam, uri + 5, sys);
    if (rc != FC_OK) {
        fc_camera_copy_err(err, errlen, cam->err);
        if (cam->impl) {
            v4l2_destroy(cam);
        }
        fc_camera_free(cam);
        return rc;
    }
    cam->err[0] = '\0';
    *out = cam;
    return FC_OK;
}

fc_result fc_camera_v4l2_list_sys(const fc_v4l2_sys *sys, fc_camera_desc *out, size_t cap, size_t *count)
{
    size_t n = 0;
    for (int i = 0; i < 64; i++) {
        char uri[32];
        snprintf(uri, sizeof uri, "v4l2:/dev/video%d", i);
        fc_camera *cam = NULL;
        if (fc_camera_open_v4l2_sys(uri, sys, &cam, NULL, 0) != FC_OK) {
            continue;
        }
        if (n < cap) {
            out[n] = cam->desc;
        }
        n++;
        fc_camera_close(cam);
    }
    *count = n;
    return FC_OK;
}

fc_result fc_camera_v4l2_list(fc_camera_desc *out, size_t cap, size_t *count)
{
    return fc_camera_v4l2_list_sys(&fc_v4l2_sys_kernel, out, cap, count);
}
