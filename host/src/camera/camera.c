/* The camera API's core: URI dispatch, state checks, statistics, late frames and the controller-clock mapping.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "camera_impl.h"
#include "common/monotime.h"
#include "filtercam/gantry.h"

/* The simulator lives in its own target; without it "sim:" URIs are unsupported. */
extern fc_result fc_camera_sim_open_uri(fc_camera *cam, const char *options) __attribute__((weak));

void fc_camera_config_init(fc_camera_config *cfg)
{
    if (!cfg) {
        return;
    }
    memset(cfg, 0, sizeof *cfg);
    cfg->buffers = 4;
    cfg->trigger = FC_TRIGGER_FREE_RUN;
    cfg->exposure_us = 0.0; /* the camera's current exposure */
    cfg->gain = 1.0;
    cfg->late_us = 200000;
}

const char *fc_camera_backend_name(fc_camera_backend b)
{
    switch (b) {
    case FC_CAMERA_V4L2:
        return "v4l2";
    case FC_CAMERA_LIBCAMERA:
        return "libcamera";
    case FC_CAMERA_SIM:
        return "sim";
    }
    return "unknown";
}

fc_result fc_trigger_mode_parse(const char *s, fc_trigger_mode *out)
{
    if (!s || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    for (int m = FC_TRIGGER_FREE_RUN; m <= FC_TRIGGER_PULSE_WIDTH; m++) {
        if (strcmp(s, fc_trigger_mode_name((fc_trigger_mode)m)) == 0) {
            *out = (fc_trigger_mode)m;
            return FC_OK;
        }
    }
    return FC_ERR_INVALID_ARGUMENT;
}

fc_camera *fc_camera_new(const fc_camera_ops *ops, fc_camera_backend backend, const char *uri)
{
    fc_camera *cam = calloc(1, sizeof *cam);
    if (!cam) {
        return NULL;
    }
    if (pthread_mutex_init(&cam->lock, NULL) != 0) {
        free(cam);
        return NULL;
    }
    cam->ops = ops;
    cam->desc.backend = backend;
    snprintf(cam->desc.uri, sizeof cam->desc.uri, "%s", uri);
    fc_camera_config_init(&cam->config);
    return cam;
}

void fc_camera_free(fc_camera *cam)
{
    if (!cam) {
        return;
    }
    pthread_mutex_destroy(&cam->lock);
    free(cam);
}

fc_result fc_camera_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen)
{
    if (!count || (cap > 0 && !out)) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_camera_copy_err(err, errlen, "");
    size_t n = 0, got = 0;
    fc_result rc = fc_camera_v4l2_list(out, cap, &got);
    if (rc != FC_OK) {
        return rc;
    }
    n += got;
    got = 0;
    if (fc_camera_libcamera_list(n < cap ? out + n : NULL, n < cap ? cap - n : 0, &got, err, errlen) == FC_OK) {
        n += got;
    }
    if (fc_camera_sim_open_uri) {
        if (n < cap) {
            memset(&out[n], 0, sizeof out[n]);
            snprintf(out[n].uri, sizeof out[n].uri, "sim:");
            snprintf(out[n].name, sizeof out[n].name, "simulated sensor (forward model + sensor model)");
            snprintf(out[n].driver, sizeof out[n].driver, "sim");
            out[n].backend = FC_CAMERA_SIM;
        }
        n++;
    }
    *count = n;
    return FC_OK;
}

fc_result fc_camera_open(const char *uri, fc_camera **out, char *err, size_t errlen)
{
    if (!uri || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    static const struct {
        const char *scheme;
        fc_camera_backend backend;
    } schemes[] = {{"v4l2:", FC_CAMERA_V4L2}, {"libcamera:", FC_CAMERA_LIBCAMERA}, {"sim:", FC_CAMERA_SIM}};
    for (size_t i = 0; i < sizeof schemes / sizeof schemes[0]; i++) {
        size_t len = strlen(schemes[i].scheme);
        if (strncmp(uri, schemes[i].scheme, len) != 0) {
            continue;
        }
        if (strlen(uri) >= FC_CAMERA_URI_MAX) {
            fc_camera_copy_err(err, errlen, "camera URI is too long");
            return FC_ERR_INVALID_ARGUMENT;
        }
        fc_camera *cam = fc_camera_new(NULL, schemes[i].backend, uri);
        if (!cam) {
            return FC_ERR_NO_MEMORY;
        }
        const char *rest = uri + len;
        fc_result rc;
        switch (schemes[i].backend) {
        case FC_CAMERA_V4L2:
            rc = fc_camera_v4l2_open(cam, rest);
            break;
        case FC_CAMERA_LIBCAMERA:
            rc = fc_camera_libcamera_open(cam, rest);
            break;
        default:
            if (!fc_camera_sim_open_uri) {
                rc = fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                                    "this program was linked without the simulated camera (filtercam_camera_sim)");
            } else {
                const char *q = strchr(rest, '?');
                if (*rest != '\0' && !q) {
                    rc = fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "write sim options after '?', e.g. sim:?seed=2");
                } else {
                    rc = fc_camera_sim_open_uri(cam, q ? q + 1 : NULL);
                }
            }
            break;
        }
        if (rc != FC_OK) {
            fc_camera_copy_err(err, errlen, cam->err);
            if (cam->ops && cam->impl) {
                cam->ops->destroy(cam);
            }
            fc_camera_free(cam);
            return rc;
        }
        cam->err[0] = '\0';
        *out = cam;
        return FC_OK;
    }
    if (err && errlen > 0) {
        snprintf(err, errlen,
                 "camera URI '%s' is not understood: use v4l2:/dev/videoN, libcamera:<id or index> or "
                 "sim:[?options] (`filtercam camera list` shows what is there)",
                 uri);
    }
    return FC_ERR_INVALID_ARGUMENT;
}

void fc_camera_close(fc_camera *cam)
{
    if (!cam) {
        return;
    }
    if (cam->streaming) {
        cam->ops->stop(cam);
    }
    cam->ops->destroy(cam);
    fc_camera_free(cam);
}

const char *fc_camera_last_error(const fc_camera *cam)
{
    return cam ? cam->err : "no camera";
}

fc_result fc_camera_describe(const fc_camera *cam, fc_camera_desc *out)
{
    if (!cam || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = cam->desc;
    return FC_OK;
}

/* Run a backend call under the handle's lock, clearing the message first. */
#define LOCKED(cam, call)                                                                                              \
    do {                                                                                                               \
        pthread_mutex_lock(&(cam)->lock);                                                                              \
        (cam)->err[0] = '\0';                                                                                          \
        fc_result rc_ = (call);                                                                                        \
        pthread_mutex_unlock(&(cam)->lock);                                                                            \
        return rc_;                                                                                                    \
    } while (0)

fc_result fc_camera_formats(fc_camera *cam, fc_camera_format *out, size_t cap, size_t *count)
{
    if (!cam || !count || (cap > 0 && !out)) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, cam->ops->formats(cam, out, cap, count));
}

fc_result fc_camera_ranges_get(fc_camera *cam, fc_camera_ranges *out)
{
    if (!cam || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, cam->ops->ranges(cam, out));
}

static fc_result check_exposure_gain(fc_camera *cam, double exposure_us, double gain)
{
    if (!isfinite(exposure_us) || exposure_us <= 0) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "exposure %g µs is not a positive time", exposure_us);
    }
    if (!isfinite(gain) || gain <= 0) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "gain %g is not a positive factor", gain);
    }
    return FC_OK;
}

static fc_result configure_locked(fc_camera *cam, const fc_camera_config *cfg, fc_camera_config *applied)
{
    if (cam->streaming) {
        return fc_camera_fail(cam, FC_ERR_STATE, "configure needs a stopped camera: stop it first");
    }
    if (cam->held > 0) {
        return fc_camera_fail(cam, FC_ERR_STATE, "%u frames are still held: release them before configuring",
                              cam->held);
    }
    /* exposure 0: keep the camera's own (below: every other value must be a positive time). */
    fc_result rc = check_exposure_gain(cam, cfg->exposure_us == 0.0 ? 1.0 : cfg->exposure_us, cfg->gain);
    if (rc != FC_OK) {
        return rc;
    }
    if (cfg->buffers < 1) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "the buffer queue needs at least one buffer");
    }
    if (cfg->trigger > FC_TRIGGER_PULSE_WIDTH) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "unknown trigger mode %d", (int)cfg->trigger);
    }
    fc_camera_config got = *cfg;
    cam->configured = 0;
    rc = cam->ops->configure(cam, cfg, &got);
    if (rc != FC_OK) {
        return rc;
    }
    cam->config = got;
    cam->configured = 1;
    if (applied) {
        *applied = got;
    }
    return FC_OK;
}

fc_result fc_camera_configure(fc_camera *cam, const fc_camera_config *cfg, fc_camera_config *applied)
{
    if (!cam || !cfg) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, configure_locked(cam, cfg, applied));
}

fc_result fc_camera_current_format(fc_camera *cam, fc_camera_format *fmt, uint32_t *width, uint32_t *height)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!cam->configured) {
        return fc_camera_fail(cam, FC_ERR_STATE, "not configured yet: call configure first");
    }
    fc_camera_format all[64];
    size_t n = 0;
    fc_result rc = fc_camera_formats(cam, all, 64, &n);
    if (rc != FC_OK) {
        return rc;
    }
    for (size_t i = 0; i < n && i < 64; i++) {
        if (all[i].fourcc != cam->config.fourcc) {
            continue;
        }
        if (fmt) {
            *fmt = all[i];
        }
        if (width) {
            *width = cam->config.width;
        }
        if (height) {
            *height = cam->config.height;
        }
        return FC_OK;
    }
    return fc_camera_fail(cam, FC_ERR_STATE, "the configured format is no longer offered");
}

static fc_result set_exposure_locked(fc_camera *cam, double exposure_us)
{
    fc_result rc = check_exposure_gain(cam, exposure_us, 1.0);
    if (rc != FC_OK) {
        return rc;
    }
    rc = cam->ops->set_exposure(cam, exposure_us);
    if (rc == FC_OK) {
        cam->config.exposure_us = exposure_us;
    }
    return rc;
}

fc_result fc_camera_set_exposure(fc_camera *cam, double exposure_us)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, set_exposure_locked(cam, exposure_us));
}

static fc_result set_gain_locked(fc_camera *cam, double gain)
{
    fc_result rc = check_exposure_gain(cam, 1.0, gain);
    if (rc != FC_OK) {
        return rc;
    }
    rc = cam->ops->set_gain(cam, gain);
    if (rc == FC_OK) {
        cam->config.gain = gain;
    }
    return rc;
}

fc_result fc_camera_set_gain(fc_camera *cam, double gain)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, set_gain_locked(cam, gain));
}

static fc_result set_trigger_locked(fc_camera *cam, fc_trigger_mode mode)
{
    if (mode > FC_TRIGGER_PULSE_WIDTH) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "unknown trigger mode %d", (int)mode);
    }
    fc_result rc = cam->ops->set_trigger(cam, mode);
    if (rc == FC_OK) {
        cam->config.trigger = mode;
    }
    return rc;
}

fc_result fc_camera_set_trigger(fc_camera *cam, fc_trigger_mode mode)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, set_trigger_locked(cam, mode));
}

static fc_result start_locked(fc_camera *cam)
{
    if (!cam->configured) {
        return fc_camera_fail(cam, FC_ERR_STATE, "not configured: call configure before start");
    }
    if (cam->streaming) {
        return fc_camera_fail(cam, FC_ERR_STATE, "already streaming");
    }
    fc_result rc = cam->ops->start(cam);
    if (rc != FC_OK) {
        return rc;
    }
    memset(&cam->stats, 0, sizeof cam->stats);
    cam->streaming = 1;
    return FC_OK;
}

fc_result fc_camera_start(fc_camera *cam)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, start_locked(cam));
}

static fc_result stop_locked(fc_camera *cam)
{
    if (!cam->streaming) {
        return FC_OK;
    }
    cam->streaming = 0;
    return cam->ops->stop(cam);
}

fc_result fc_camera_stop(fc_camera *cam)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, stop_locked(cam));
}

int fc_camera_host_to_controller(struct fc_gantry *gantry, int64_t host_ns, uint64_t *dev_us, double *bound_us)
{
    /* The controller client's one clock estimator maps it; µs are the clocks' common resolution. */
    const int64_t host_us = host_ns >= 0 ? (host_ns + 500) / 1000 : -((-host_ns + 500) / 1000);
    return fc_gantry_host_to_device(gantry, host_us, dev_us, bound_us) == FC_OK ? 0 : -1;
}

fc_result fc_camera_dequeue(fc_camera *cam, int timeout_ms, fc_camera_frame *out)
{
    if (!cam || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    pthread_mutex_lock(&cam->lock);
    cam->err[0] = '\0';
    int streaming = cam->streaming;
    pthread_mutex_unlock(&cam->lock);
    if (!streaming) {
        return fc_camera_fail(cam, FC_ERR_STATE, "not streaming: call start before dequeue");
    }
    memset(out, 0, sizeof *out);
    out->info.trigger_index = -1;
    /* The wait runs unlocked so that another thread may release frames meanwhile. */
    fc_result rc = cam->ops->dequeue(cam, timeout_ms, out);
    if (rc != FC_OK) {
        return rc;
    }
    pthread_mutex_lock(&cam->lock);
    if (!cam->backend_times_frames) {
        /* An unknown exposure counts as none: such a frame is judged late from its timestamp. */
        const int64_t exposure_ns = out->info.exposure_known ? (int64_t)llround(out->info.exposure_us * 1000.0) : 0;
        const int64_t end_ns = out->info.timestamp_ns + (out->info.timestamp_eof ? 0 : exposure_ns);
        out->info.late = fc_mono_ns() - end_ns > (int64_t)cam->config.late_us * 1000;
        if (cam->gantry) {
            out->info.controller_time_valid =
                fc_camera_host_to_controller(cam->gantry, out->info.timestamp_ns, &out->info.controller_us,
                                             &out->info.controller_bound_us) == 0;
        }
    }
    cam->held++;
    cam->stats.delivered++;
    cam->stats.dropped += out->info.dropped_before;
    cam->stats.renumbered += out->info.renumbered;
    cam->stats.late += out->info.late;
    cam->stats.errors += out->info.error;
    pthread_mutex_unlock(&cam->lock);
    return FC_OK;
}

fc_result fc_camera_release(fc_camera *cam, const fc_camera_frame *frame)
{
    if (!cam || !frame) {
        return FC_ERR_NULL_ARGUMENT;
    }
    pthread_mutex_lock(&cam->lock);
    fc_result rc = cam->held > 0 ? cam->ops->release(cam, frame->slot)
                                 : fc_camera_fail(cam, FC_ERR_STATE, "no frame is held: released twice?");
    /* Only a slot that was not held stays counted; a failed requeue still gave the buffer back. */
    if (rc != FC_ERR_INVALID_ARGUMENT && rc != FC_ERR_STATE) {
        cam->held--;
        if (cam->streaming) {
            cam->stats.requeued++;
        }
    }
    pthread_mutex_unlock(&cam->lock);
    return rc;
}

void fc_camera_interrupt(fc_camera *cam)
{
    if (cam) {
        cam->ops->interrupt(cam);
    }
}

fc_result fc_camera_stats_get(fc_camera *cam, fc_camera_stats *out)
{
    if (!cam || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    pthread_mutex_lock(&cam->lock);
    *out = cam->stats;
    pthread_mutex_unlock(&cam->lock);
    return FC_OK;
}

static fc_result attach_locked(fc_camera *cam, struct fc_gantry *gantry)
{
    if (cam->ops->attach) {
        fc_result rc = cam->ops->attach(cam, gantry);
        if (rc != FC_OK) {
            return rc;
        }
    }
    cam->gantry = gantry;
    return FC_OK;
}

fc_result fc_camera_attach_controller(fc_camera *cam, struct fc_gantry *gantry)
{
    if (!cam) {
        return FC_ERR_NULL_ARGUMENT;
    }
    LOCKED(cam, attach_locked(cam, gantry));
}
