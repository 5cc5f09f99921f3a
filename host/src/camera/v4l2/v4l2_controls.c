/* The V4L2 backend's controls: exposure and gain through the standard controls with the auto modes off, and the
 * trigger mode (a driver's "Trigger Mode" control, or a sysfs parameter such as the imx296's trigger_mode).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "v4l2_internal.h"

static v4l2_cam *impl(fc_camera *cam)
{
    return (v4l2_cam *)cam->impl;
}

/* 1 and *q filled if the control exists and is usable. */
static int query(v4l2_cam *v, uint32_t id, struct v4l2_queryctrl *q)
{
    memset(q, 0, sizeof *q);
    q->id = id;
    if (v4l2_xioctl(v, VIDIOC_QUERYCTRL, q) < 0) {
        return 0;
    }
    return !(q->flags & V4L2_CTRL_FLAG_DISABLED);
}

static int get_ctrl(v4l2_cam *v, uint32_t id, int32_t *value)
{
    struct v4l2_control c = {.id = id};
    if (v4l2_xioctl(v, VIDIOC_G_CTRL, &c) < 0) {
        return -1;
    }
    *value = c.value;
    return 0;
}

static fc_result set_ctrl(fc_camera *cam, uint32_t id, int32_t value, const char *name)
{
    v4l2_cam *v = impl(cam);
    struct v4l2_control c = {.id = id, .value = value};
    if (v4l2_xioctl(v, VIDIOC_S_CTRL, &c) < 0) {
        char what[96];
        snprintf(what, sizeof what, "setting %s to %d", name, (int)value);
        if (errno == EBUSY || errno == EACCES) {
            return fc_camera_fail(cam, FC_ERR_DEVICE, "%s: the driver refuses it now (%s)", what, strerror(errno));
        }
        return v4l2_fail_errno(cam, errno, what);
    }
    return FC_OK;
}

static int64_t get_ctrl64(v4l2_cam *v, uint32_t id)
{
    struct v4l2_ext_control c;
    memset(&c, 0, sizeof c);
    c.id = id;
    struct v4l2_ext_controls cs;
    memset(&cs, 0, sizeof cs);
    cs.which = V4L2_CTRL_WHICH_CUR_VAL;
    cs.count = 1;
    cs.controls = &c;
    if (v4l2_xioctl(v, VIDIOC_G_EXT_CTRLS, &cs) < 0) {
        return -1;
    }
    return c.value64;
}

/* "Trigger Mode" → "triggermode". */
static void squash(const char *in, char *out, size_t len)
{
    size_t n = 0;
    for (; *in && n + 1 < len; in++) {
        if (isalnum((unsigned char)*in)) {
            out[n++] = (char)tolower((unsigned char)*in);
        }
    }
    out[n] = '\0';
}

/* Which trigger mode a menu item's name means: −1 none. */
static int menu_mode(const char *name)
{
    char s[64];
    squash(name, s, sizeof s);
    if (strstr(s, "width") || strstr(s, "level") || strstr(s, "pulse")) {
        return FC_TRIGGER_PULSE_WIDTH;
    }
    if (strstr(s, "edge") || strstr(s, "external") || strstr(s, "ext") || strcmp(s, "on") == 0 ||
        strcmp(s, "trigger") == 0) {
        return FC_TRIGGER_EXTERNAL;
    }
    if (strstr(s, "off") || strstr(s, "free") || strstr(s, "disable") || strstr(s, "none") || strstr(s, "continuous") ||
        strstr(s, "master")) {
        return FC_TRIGGER_FREE_RUN;
    }
    return -1;
}

static void discover_trigger(v4l2_cam *v)
{
    v->trigger_kind = V4L2_TRIGGER_NONE;
    v->trigger_value[0] = 0;
    v->trigger_value[1] = v->trigger_value[2] = -1;
    struct v4l2_queryctrl q;
    memset(&q, 0, sizeof q);
    q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
    while (v4l2_xioctl(v, VIDIOC_QUERYCTRL, &q) == 0) {
        char name[40];
        squash((const char *)q.name, name, sizeof name);
        if (!(q.flags & V4L2_CTRL_FLAG_DISABLED) && strcmp(name, "triggermode") == 0) {
            v->trigger_kind = V4L2_TRIGGER_CONTROL;
            v->trigger_id = q.id;
            if (q.type == V4L2_CTRL_TYPE_MENU) {
                v->trigger_value[0] = -1;
                for (int32_t i = q.minimum; i <= q.maximum; i++) {
                    struct v4l2_querymenu m;
                    memset(&m, 0, sizeof m);
                    m.id = q.id;
                    m.index = (uint32_t)i;
                    if (v4l2_xioctl(v, VIDIOC_QUERYMENU, &m) < 0) {
                        continue;
                    }
                    int mode = menu_mode((const char *)m.name);
                    if (mode >= 0 && v->trigger_value[mode] < 0) {
                        v->trigger_value[mode] = i;
                    }
                }
            } else {
                /* An integer or boolean "trigger mode": 0 free-running, 1 triggered by edge. */
                v->trigger_value[0] = 0;
                v->trigger_value[1] = 1;
            }
            return;
        }
        q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
    }
    if (v->trigger_param[0]) {
        v->trigger_kind = V4L2_TRIGGER_SYSFS;
        v->trigger_value[FC_TRIGGER_PULSE_WIDTH] = 1;
    }
}

fc_result v4l2_controls_discover(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    struct v4l2_queryctrl q;
    v->exposure_kind = V4L2_EXPOSURE_NONE;
    if (query(v, V4L2_CID_EXPOSURE_ABSOLUTE, &q)) {
        v->exposure_kind = V4L2_EXPOSURE_ABS_100US;
    } else if (query(v, V4L2_CID_EXPOSURE, &q)) {
        v->exposure_kind = V4L2_EXPOSURE_LINES;
        /* Line time = (width + horizontal blanking) / pixel rate, as libcamera derives it. */
        int32_t hblank = 0;
        int64_t rate = get_ctrl64(v, V4L2_CID_PIXEL_RATE);
        uint32_t width = v->width;
        if (width == 0) { /* not configured yet: the line of the driver's current format */
            struct v4l2_format cur;
            memset(&cur, 0, sizeof cur);
            cur.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            if (v4l2_xioctl(v, VIDIOC_G_FMT, &cur) == 0) {
                width = cur.fmt.pix.width;
            }
        }
        if (v->line_us_option > 0) {
            v->line_us = v->line_us_option;
        } else if (rate > 0 && get_ctrl(v, V4L2_CID_HBLANK, &hblank) == 0 && width > 0) {
            v->line_us = ((double)width + hblank) / (double)rate * 1e6;
        } else {
            return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                                  "its exposure control counts sensor lines but the "
                                  "driver gives no PIXEL_RATE/HBLANK to time them: add "
                                  "?line_us=<line time in µs> to the URI");
        }
    }
    v->gain_id = 0;
    if (query(v, V4L2_CID_ANALOGUE_GAIN, &q) || query(v, V4L2_CID_GAIN, &q)) {
        v->gain_id = q.id;
        v->gain_min = q.minimum;
        v->gain_max = q.maximum;
    }
    discover_trigger(v);
    return FC_OK;
}

/* Control value ↔ linear gain: gain_db (dB per step), gain_unity (value of gain 1), else the raw value itself. */
static double gain_of_raw(const v4l2_cam *v, double raw)
{
    if (v->gain_db_step > 0) {
        return pow(10.0, raw * v->gain_db_step / 20.0);
    }
    if (v->gain_unity > 0) {
        return raw / v->gain_unity;
    }
    return raw;
}

static double raw_of_gain(const v4l2_cam *v, double gain)
{
    if (v->gain_db_step > 0) {
        return 20.0 * log10(gain) / v->gain_db_step;
    }
    if (v->gain_unity > 0) {
        return gain * v->gain_unity;
    }
    return gain;
}

static double exposure_unit_us(const v4l2_cam *v)
{
    return v->exposure_kind == V4L2_EXPOSURE_ABS_100US ? 100.0 : v->line_us;
}

fc_result v4l2_controls_ranges(fc_camera *cam, fc_camera_ranges *out)
{
    v4l2_cam *v = impl(cam);
    memset(out, 0, sizeof *out);
    struct v4l2_queryctrl q;
    const uint32_t id = v->exposure_kind == V4L2_EXPOSURE_ABS_100US ? V4L2_CID_EXPOSURE_ABSOLUTE : V4L2_CID_EXPOSURE;
    if (v->exposure_kind != V4L2_EXPOSURE_NONE && query(v, id, &q)) {
        const double unit = exposure_unit_us(v);
        out->exposure_min_us = q.minimum * unit;
        out->exposure_max_us = q.maximum * unit;
        out->exposure_step_us = (q.step > 0 ? q.step : 1) * unit;
    }
    if (v->gain_id) {
        out->gain_min = gain_of_raw(v, v->gain_min);
        out->gain_max = gain_of_raw(v, v->gain_max);
    }
    out->trigger_modes = FC_TRIGGER_BIT(FC_TRIGGER_FREE_RUN);
    for (int m = 1; m <= FC_TRIGGER_PULSE_WIDTH; m++) {
        if (v->trigger_value[m] >= 0) {
            out->trigger_modes |= FC_TRIGGER_BIT(m);
        }
    }
    out->max_buffers = VIDEO_MAX_FRAME;
    return FC_OK;
}

fc_result v4l2_auto_off(fc_camera *cam)
{
    v4l2_cam *v = impl(cam);
    struct v4l2_queryctrl q;
    fc_result rc;
    if (query(v, V4L2_CID_EXPOSURE_AUTO, &q) &&
        (rc = set_ctrl(cam, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "auto exposure")) != FC_OK) {
        return rc;
    }
    if (query(v, V4L2_CID_AUTOGAIN, &q) && (rc = set_ctrl(cam, V4L2_CID_AUTOGAIN, 0, "auto gain")) != FC_OK) {
        return rc;
    }
    if (query(v, V4L2_CID_AUTO_WHITE_BALANCE, &q) &&
        (rc = set_ctrl(cam, V4L2_CID_AUTO_WHITE_BALANCE, 0, "auto white balance")) != FC_OK) {
        return rc;
    }
    return FC_OK;
}

fc_result v4l2_set_exposure(fc_camera *cam, double exposure_us)
{
    v4l2_cam *v = impl(cam);
    if (v->trigger == FC_TRIGGER_PULSE_WIDTH) {
        /* The pulse width is the exposure: the sensor's control is not used; record what the controller fires. */
        if (exposure_us == 0.0) {
            return fc_camera_fail_pulse_width_unknown(cam);
        }
        v->exposure_applied_us = exposure_us + v->pulse_offset_us;
        v->exposure_known = 1;
        return FC_OK;
    }
    if (v->exposure_kind == V4L2_EXPOSURE_NONE) {
        /* Like other capture software: a node without the control (vivid, v4l2loopback, many webcams in their
         * YUV modes) free-runs at its own timing, and no frame pretends to know its exposure. */
        v->exposure_known = 0;
        v->exposure_applied_us = NAN;
        if (exposure_us == 0.0) {
            return FC_OK;
        }
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "'%s' has no exposure control (neither "
                              "V4L2_CID_EXPOSURE_ABSOLUTE nor V4L2_CID_EXPOSURE), so an "
                              "exposure of %g µs cannot be set; configure it without an "
                              "exposure (CLI: omit --exposure) to let it free-run at its own "
                              "timing, or use a camera with manual exposure",
                              cam->desc.name, exposure_us);
    }
    const uint32_t id = v->exposure_kind == V4L2_EXPOSURE_ABS_100US ? V4L2_CID_EXPOSURE_ABSOLUTE : V4L2_CID_EXPOSURE;
    const double unit = exposure_unit_us(v);
    if (exposure_us != 0.0) {
        fc_camera_ranges r;
        v4l2_controls_ranges(cam, &r);
        if (exposure_us < r.exposure_min_us || exposure_us > r.exposure_max_us) {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                                  "exposure %g µs is outside the camera's range %g .. %g µs", exposure_us,
                                  r.exposure_min_us, r.exposure_max_us);
        }
        fc_result rc = set_ctrl(cam, id, (int32_t)lround(exposure_us / unit), "exposure");
        if (rc != FC_OK) {
            return rc;
        }
    } /* else: keep the current value, read back below */
    int32_t got = 0;
    if (get_ctrl(v, id, &got) < 0) {
        return v4l2_fail_errno(cam, errno, "reading the exposure back");
    }
    v->exposure_applied_us = got * unit;
    v->exposure_known = 1;
    if (v->streaming) {
        v4l2_mark_in_flight_stale(cam);
    }
    return FC_OK;
}

fc_result v4l2_set_gain(fc_camera *cam, double gain)
{
    v4l2_cam *v = impl(cam);
    if (!v->gain_id) {
        if (fabs(gain - 1.0) > 1e-9) {
            return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "has no gain control: only gain 1 is possible");
        }
        v->gain_applied = 1.0;
        v->gain_raw = 0;
        return FC_OK;
    }
    const double raw = raw_of_gain(v, gain);
    if (raw < v->gain_min - 0.5 || raw > v->gain_max + 0.5) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "gain %g is outside the camera's range %g .. %g%s", gain,
                              gain_of_raw(v, v->gain_min), gain_of_raw(v, v->gain_max),
                              v->gain_unity > 0 || v->gain_db_step > 0 ? ""
                                                                       : " (driver units: add ?gain_unity= or "
                                                                         "?gain_db= to the URI for a linear gain)");
    }
    fc_result rc = set_ctrl(cam, v->gain_id, (int32_t)lround(raw), "gain");
    if (rc != FC_OK) {
        return rc;
    }
    int32_t got = 0;
    if (get_ctrl(v, v->gain_id, &got) < 0) {
        return v4l2_fail_errno(cam, errno, "reading the gain back");
    }
    v->gain_raw = got;
    v->gain_applied = gain_of_raw(v, got);
    if (v->streaming) {
        v4l2_mark_in_flight_stale(cam);
    }
    return FC_OK;
}

static fc_result write_sysfs(fc_camera *cam, const char *path, int value)
{
    v4l2_cam *v = impl(cam);
    int fd = v->sys->open(path, O_WRONLY);
    if (fd < 0) {
        char what[200];
        snprintf(what, sizeof what, "opening the trigger parameter %s", path);
        return v4l2_fail_errno(cam, errno, what);
    }
    char buf[4];
    int n = snprintf(buf, sizeof buf, "%d\n", value);
    ssize_t w = v->sys->write(fd, buf, (size_t)n);
    int err = errno;
    v->sys->close(fd);
    if (w != n) {
        return v4l2_fail_errno(cam, w < 0 ? err : EIO, "writing the trigger parameter");
    }
    return FC_OK;
}

fc_result v4l2_set_trigger(fc_camera *cam, fc_trigger_mode mode)
{
    v4l2_cam *v = impl(cam);
    if (v->streaming) {
        return fc_camera_fail(cam, FC_ERR_STATE, "the trigger mode of a V4L2 camera changes only while stopped");
    }
    if (v->trigger_value[mode] < 0) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "'%s' offers no %s trigger mode%s", cam->desc.name,
                              fc_trigger_mode_name(mode),
                              v->trigger_kind == V4L2_TRIGGER_NONE
                                  ? " (no 'Trigger Mode' control; for a sensor switched by a module parameter add "
                                    "?trigger_param=/sys/module/<sensor>/parameters/trigger_mode)"
                                  : "");
    }
    fc_result rc = FC_OK;
    if (v->trigger_kind == V4L2_TRIGGER_CONTROL) {
        rc = set_ctrl(cam, v->trigger_id, v->trigger_value[mode], "the trigger mode");
    } else if (v->trigger_kind == V4L2_TRIGGER_SYSFS) {
        rc = write_sysfs(cam, v->trigger_param, v->trigger_value[mode]);
    }
    if (rc == FC_OK) {
        v->trigger = mode;
    }
    return rc;
}
