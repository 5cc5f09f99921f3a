/* The calibration capture sequence through the camera API, and the fits on its frames.
 * SPDX-License-Identifier: MIT */
#include "filtercam/calib_run.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "errmsg.h"
#include "filtercam/gantry.h"

fc_result fc_aux_light_set(void *user, int on)
{
    const fc_aux_light *a = user;
    if (!a || !a->gantry) {
        return FC_ERR_NULL_ARGUMENT;
    }
    return fc_gantry_set_aux(a->gantry, a->mask, on ? a->mask : 0, NULL) == 0 ? FC_OK : FC_ERR_DEVICE;
}

/* Captured frames: one contiguous block, frame k at k·w·h. */
typedef struct series {
    uint16_t *pixels;
    fc_calib_frame *frames;
    uint32_t count, cap;
    uint32_t w, h;
} series;

static fc_result series_init(series *s, uint32_t cap, uint32_t w, uint32_t h)
{
    *s = (series){.cap = cap, .w = w, .h = h};
    s->pixels = malloc((size_t)cap * w * h * sizeof *s->pixels);
    s->frames = malloc(cap * sizeof *s->frames);
    return s->pixels && s->frames ? FC_OK : FC_ERR_NO_MEMORY;
}

static void series_free(series *s)
{
    free(s->pixels);
    free(s->frames);
}

/* Frames captured so far of the whole plan, for its progress callback. */
typedef struct progress {
    const fc_calib_plan *plan;
    uint32_t done, total;
} progress;

/* `count` frames at exposure t: started, dequeued, copied (8-bit samples widened), released, stopped. The fits use
 * the exposure each frame says was applied. */
static fc_result capture(fc_camera *cam, double t, uint32_t count, progress *pg, series *s, char *err, size_t errlen)
{
    const int32_t timeout_ms = pg->plan->timeout_ms;
    fc_result r = fc_camera_set_exposure(cam, t * 1e6);
    if (r != FC_OK) {
        return fc_fail(err, errlen, r, "exposure %g s: %s", t, fc_camera_last_error(cam));
    }
    r = fc_camera_start(cam);
    if (r != FC_OK) {
        return fc_fail(err, errlen, r, "start: %s", fc_camera_last_error(cam));
    }
    for (uint32_t k = 0; k < count && r == FC_OK; ++k) {
        fc_camera_frame fr;
        r = fc_camera_dequeue(cam, timeout_ms, &fr);
        if (r != FC_OK) {
            fc_fail(err, errlen, r, "frame %u at %g s: %s", k, t, fc_camera_last_error(cam));
            break;
        }
        if (fr.width != s->w || fr.height != s->h || fr.sample == FC_SAMPLE_F32) {
            r = fc_fail(err, errlen, FC_ERR_UNSUPPORTED, "frame %ux%u of %s samples: calibration needs raw %ux%u",
                        fr.width, fr.height, fr.sample == FC_SAMPLE_F32 ? "float" : "integer", s->w, s->h);
        } else {
            uint16_t *dst = s->pixels + (size_t)s->count * s->w * s->h;
            for (uint32_t y = 0; y < s->h; ++y) {
                const unsigned char *row = (const unsigned char *)fr.data + (size_t)y * fr.stride;
                if (fr.sample == FC_SAMPLE_U16) {
                    memcpy(dst + (size_t)y * s->w, row, s->w * sizeof *dst);
                } else {
                    for (uint32_t x = 0; x < s->w; ++x) {
                        dst[(size_t)y * s->w + x] = row[x];
                    }
                }
            }
            s->frames[s->count++] =
                (fc_calib_frame){.data = dst, .stride = s->w, .exposure_s = fr.info.exposure_us * 1e-6};
        }
        const fc_result rel = fc_camera_release(cam, &fr);
        if (r == FC_OK && rel != FC_OK) {
            r = fc_fail(err, errlen, rel, "release: %s", fc_camera_last_error(cam));
        }
        pg->done++;
        if (r == FC_OK && pg->plan->progress) {
            r = pg->plan->progress(pg->plan->progress_user, pg->done, pg->total);
            if (r != FC_OK) {
                fc_fail(err, errlen, r, "stopped after %u of %u frames", pg->done, pg->total);
            }
        }
    }
    const fc_result st = fc_camera_stop(cam);
    if (r == FC_OK && st != FC_OK) {
        r = fc_fail(err, errlen, st, "stop: %s", fc_camera_last_error(cam));
    }
    return r;
}

static fc_result check_plan(const fc_calib_plan *p, char *err, size_t errlen)
{
    if (!p->dark_exposures_s || p->dark_count < 2 || p->dark_frames < 2) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "the plan needs >= 2 dark exposures of >= 2 frames each");
    }
    if (!p->flat_exposures_s || p->flat_count < 1 || p->flat_frames < 2) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "the plan needs >= 1 flat level of >= 2 frames");
    }
    for (uint32_t i = 0; i < p->dark_count; ++i) {
        if (!(p->dark_exposures_s[i] > 0)) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "dark exposure %u must be > 0 s", i);
        }
    }
    for (uint32_t i = 0; i < p->flat_count; ++i) {
        if (!(p->flat_exposures_s[i] > 0)) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "flat exposure %u must be > 0 s", i);
        }
    }
    if (!(p->overexposed_s > 0) || !(p->gain > 0)) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "the overexposed exposure and the gain must be > 0");
    }
    return FC_OK;
}

/* The sequence, after the camera was found ready; the caller switches the light off afterwards. */
static fc_result run(fc_camera *cam, const fc_calib_plan *p, fc_light_fn light, void *user, uint32_t w, uint32_t h,
                     fc_calibration *out, fc_linearity *lin, char *err, size_t errlen)
{
    series dark, flat, over;
    fc_result r = series_init(&dark, p->dark_count * p->dark_frames, w, h);
    if (r == FC_OK) {
        r = series_init(&flat, p->flat_count * p->flat_frames, w, h);
    }
    if (r == FC_OK) {
        r = series_init(&over, 1, w, h);
    }
    if (r != FC_OK) {
        r = fc_fail(err, errlen, r, "no memory for the calibration frames");
    }
    progress pg = {.plan = p, .total = p->dark_count * p->dark_frames + p->flat_count * p->flat_frames + 1};
    if (r == FC_OK && (r = light(user, 0)) != FC_OK) {
        r = fc_fail(err, errlen, r, "cannot switch the light off");
    }
    for (uint32_t i = 0; r == FC_OK && i < p->dark_count; ++i) {
        r = capture(cam, p->dark_exposures_s[i], p->dark_frames, &pg, &dark, err, errlen);
    }
    if (r == FC_OK && (r = light(user, 1)) != FC_OK) {
        r = fc_fail(err, errlen, r, "cannot switch the light on (is the interlock closed?)");
    }
    for (uint32_t i = 0; r == FC_OK && i < p->flat_count; ++i) {
        r = capture(cam, p->flat_exposures_s[i], p->flat_frames, &pg, &flat, err, errlen);
    }
    if (r == FC_OK) {
        r = capture(cam, p->overexposed_s, 1, &pg, &over, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_calibration_init(out, w, h, 0.0);
    }
    if (r == FC_OK) {
        r = fc_calibration_fit_dark(out, dark.frames, dark.count, p->hot_sigmas, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_calibration_fit_saturation(out, over.frames, p->saturation_margin_dn, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_calibration_fit_flat(out, flat.frames, flat.count, p->dead_tolerance, lin, err, errlen);
    }
    if (r == FC_OK) {
        fc_calibration_set_id(out);
    } else if (out->black) {
        fc_calibration_free(out);
    }
    series_free(&dark);
    series_free(&flat);
    series_free(&over);
    return r;
}

fc_result fc_calibrate_camera(fc_camera *cam, const fc_calib_plan *plan, fc_light_fn light, void *light_user,
                              fc_calibration *out, fc_linearity *lin, char *err, size_t errlen)
{
    if (!cam || !plan || !light || !out) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "camera, plan, light switch and result are required");
    }
    memset(out, 0, sizeof *out);
    fc_result r = check_plan(plan, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    fc_camera_format fmt;
    uint32_t w = 0, h = 0;
    r = fc_camera_current_format(cam, &fmt, &w, &h);
    if (r != FC_OK) {
        return fc_fail(err, errlen, r, "the camera is not configured: %s", fc_camera_last_error(cam));
    }
    r = fc_camera_set_gain(cam, plan->gain);
    if (r != FC_OK) {
        return fc_fail(err, errlen, r, "gain %g: %s", plan->gain, fc_camera_last_error(cam));
    }
    r = run(cam, plan, light, light_user, w, h, out, lin, err, errlen);
    const fc_result off = light(light_user, 0); /* always: the light does not stay on after calibration */
    if (r == FC_OK && off != FC_OK) {
        fc_calibration_free(out);
        r = fc_fail(err, errlen, off, "cannot switch the light off after the flats");
    }
    return r;
}
