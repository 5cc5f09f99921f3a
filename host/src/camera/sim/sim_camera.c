/* The simulated camera: forward model + sensor model, frames made when the simulated controller fires its trigger.
 *
 * Triggered modes: a render thread watches the controller's trigger log. Each pulse that has ended claims a free
 * buffer (the bounded queue: `buffers` deep) and is rendered there at once, or — every buffer claimed, ready or held
 * by the caller — is dropped and reported on the next frame. The frame then waits for dequeue; one delivered more
 * than late_us after its exposure ended is late. Free-run mode renders on demand at dequeue (the sensor's own
 * timing has no event to follow). With a trigger input GPIO line the render thread reads its edges instead of the
 * controller's trigger log (gpio_pulses).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/videodev2.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../camera_impl.h"
#include "../format.h"
#include "fcsim/sim.h"
#include "filtercam/camera_sim.h"
#include "filtercam/gantry.h"
#include "filtercam/gpio.h"
#include "filtercam/transport.h"
#include "filtercam/transport_sim.h"

enum slot_state { SLOT_FREE = 0, SLOT_CLAIMED, SLOT_READY, SLOT_HELD };

typedef struct sim_slot {
    enum slot_state state;     /* FREE → CLAIMED (a pulse's frame, to render) → READY → HELD (by the caller) */
    void *pixels;              /* uint8, uint16 or float samples */
    double *irradiance;        /* the noise-free W/m² of this frame */
    fc_camera_frame_info info; /* set when claimed; the render only adds pixels */
    uint64_t order;            /* claim order: frames are rendered and handed out in it */
    int64_t seen_ns;           /* CLOCK_MONOTONIC when the end of its exposure was seen (claimed) */
} sim_slot;

typedef struct sim_cam {
    fc_sim_camera_config cfg;
    fc_source default_source;
    fc_filter1d default_profile;
    fc_head_filter default_filter;
    fc_sensor *sensor;
    fc_camera_format fmt;
    struct fcsim *sim;        /* the controller it follows (not owned); NULL: none */
    struct fc_gantry *gantry; /* for mapping trigger times to host time; NULL: none */
    fc_gpio *gpio;            /* the trigger input line (its STROBE role: an input with edges); NULL: none */
    uint64_t gpio_pulses;     /* pulses seen on it since open */
    int gpio_high;            /* a rising edge was read, its falling edge not yet */
    int64_t gpio_rise_ns;     /* that rising edge */
    double gpio_rise_head[4]; /* the head then */
    sim_slot *slots;
    uint32_t nslots;
    fc_trigger_mode trigger;
    double exposure_us, gain;
    uint64_t frames;          /* frames made since start (the sequence) */
    uint64_t next_pulse;      /* the next trigger pulse to serve */
    uint32_t dropped_pending; /* pulses lost since the last frame made */
    uint32_t drop_injected;   /* pulses still to lose on purpose (fc_camera_sim_drop_pulses) */
    uint32_t unplug_left;     /* frames still handed out before the injected unplug; 0: none armed */
    int gone;                 /* unplugged: every dequeue and start fails with FC_ERR_DISCONNECTED */
    uint64_t order_counter;
    uint32_t late_us;
    const double *last_irradiance;
    volatile int woken;
    pthread_mutex_t lock;      /* slot states, counters, controls: the render thread, dequeue and release share them */
    pthread_cond_t changed;    /* a slot was claimed, rendered or released, or the render thread must stop */
    pthread_mutex_t render_mu; /* one render at a time (the sensor model and the forward model's scratch) */
    pthread_t render_thread;
    int render_running, render_stop;
    fc_result render_rc; /* the render thread's first failure, reported by the next dequeue */
    char render_err[FC_CAMERA_ERR_MAX];
} sim_cam;

static sim_cam *impl(fc_camera *cam)
{
    return (sim_cam *)cam->impl;
}

fc_result fc_sim_camera_config_default(fc_sim_camera_config *cfg)
{
    if (!cfg) {
        return FC_ERR_NULL_ARGUMENT;
    }
    memset(cfg, 0, sizeof *cfg);
    fc_sensor_model_default(&cfg->sensor);
    cfg->scene.filter_h_mm = 10.0;
    cfg->scene.d_mm = 30.0;
    fc_forward_options_default(&cfg->scene.forward);
    cfg->scene.forward.order = 4;
    cfg->scene.irradiance_scale = 1.0;
    cfg->scene.axis_x = 0;
    cfg->scene.axis_y = 1;
    cfg->scene.axis_sign[0] = cfg->scene.axis_sign[1] = 1.0;
    return FC_OK;
}

typedef struct parse_ctx {
    fc_sim_camera_config *cfg;
    fc_camera *cam;
} parse_ctx;

static fc_result sim_option(fc_camera *cam, const char *key, const char *value, void *ctx)
{
    fc_sim_camera_config *c = ((parse_ctx *)ctx)->cfg;
    fc_sensor_model *m = &c->sensor;
    uint32_t u = 0;
    fc_result rc;
    struct {
        const char *key;
        double *field;
        double scale;
    } doubles[] = {{"pitch_um", &m->pitch_x_mm, 1e-3},
                   {"d_mm", &c->scene.d_mm, 1},
                   {"qe", &m->quantum_efficiency, 1},
                   {"full_well", &m->full_well_e, 1},
                   {"k", &m->conversion_dn_per_e, 1},
                   {"read_noise", &m->read_noise_e, 1},
                   {"dark", &m->dark_current_e_s, 1},
                   {"prnu", &m->prnu, 1},
                   {"dsnu", &m->dsnu, 1},
                   {"black", &m->black_level_dn, 1},
                   {"gamma", &m->gamma, 1},
                   {"hot", &m->hot_fraction, 1},
                   {"hot_dark", &m->hot_dark_e_s, 1},
                   {"dead", &m->dead_fraction, 1},
                   {"x_mm", &c->head_mm[0], 1},
                   {"y_mm", &c->head_mm[1], 1},
                   {"wavelength_nm", &m->wavelength_nm, 1}};
    for (size_t i = 0; i < sizeof doubles / sizeof doubles[0]; i++) {
        if (strcmp(key, doubles[i].key) != 0) {
            continue;
        }
        double v;
        if ((rc = fc_camera_option_double(cam, key, value, &v)) != FC_OK) {
            return rc;
        }
        *doubles[i].field = v * doubles[i].scale;
        if (doubles[i].field == &m->pitch_x_mm) {
            m->pitch_y_mm = m->pitch_x_mm;
        }
        return FC_OK;
    }
    struct {
        const char *key;
        int32_t *field;
    } ints[] = {{"width", &m->width},
                {"height", &m->height},
                {"bits", &m->adc_bits},
                {"threads", &m->threads},
                {"order", &c->scene.forward.order}};
    for (size_t i = 0; i < sizeof ints / sizeof ints[0]; i++) {
        if (strcmp(key, ints[i].key) != 0) {
            continue;
        }
        if ((rc = fc_camera_option_u32(cam, key, value, &u)) != FC_OK) {
            return rc;
        }
        if (u > INT32_MAX) {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option %s=%s is too large", key, value);
        }
        *ints[i].field = (int32_t)u;
        if (ints[i].field == &m->threads) {
            c->scene.forward.threads = (int32_t)u;
        }
        return FC_OK;
    }
    if (strcmp(key, "seed") == 0) {
        char *end = NULL;
        errno = 0;
        unsigned long long v = strtoull(value, &end, 10);
        if (errno || end == value || *end || value[0] == '-') {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option seed=%s is not a non-negative integer", value);
        }
        m->seed = v;
        return FC_OK;
    }
    struct {
        const char *key;
        char *field;
    } strings[] = {{"gpio_chip", c->gpio_chip}, {"gpio_line", c->gpio_line}};
    for (size_t i = 0; i < sizeof strings / sizeof strings[0]; i++) {
        if (strcmp(key, strings[i].key) == 0) {
            if (!value[0] || strlen(value) >= sizeof c->gpio_chip) {
                return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option %s=%s: give 1 .. %zu characters", key,
                                      value, sizeof c->gpio_chip - 1);
            }
            snprintf(strings[i].field, sizeof c->gpio_chip, "%s", value);
            return FC_OK;
        }
    }
    if (strcmp(key, "output") == 0) {
        if (strcmp(value, "raw") == 0) {
            c->output_irradiance = 0;
        } else if (strcmp(value, "irradiance") == 0) {
            c->output_irradiance = 1;
        } else {
            return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "option output=%s: use raw or irradiance", value);
        }
        return FC_OK;
    }
    return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                          "unknown sim option '%s' (filtercam/camera_sim.h and "
                          "docs/camera.md list them)",
                          key);
}

fc_result fc_sim_camera_config_parse(const char *options, fc_sim_camera_config *cfg, char *err, size_t errlen)
{
    if (!cfg) {
        return FC_ERR_NULL_ARGUMENT;
    }
    fc_camera *tmp = fc_camera_new(NULL, FC_CAMERA_SIM, "sim:");
    if (!tmp) {
        return FC_ERR_NO_MEMORY;
    }
    parse_ctx ctx = {cfg, tmp};
    fc_result rc = fc_camera_parse_options(tmp, options, sim_option, &ctx);
    fc_camera_copy_err(err, errlen, tmp->err);
    fc_camera_free(tmp);
    return rc;
}

static void free_slots(sim_cam *s)
{
    for (uint32_t i = 0; i < s->nslots; i++) {
        free(s->slots[i].pixels);
        free(s->slots[i].irradiance);
    }
    free(s->slots);
    s->slots = NULL;
    s->nslots = 0;
}

static void stop_render_thread(sim_cam *s);

static void sim_destroy(fc_camera *cam)
{
    sim_cam *s = impl(cam);
    if (!s) {
        return;
    }
    stop_render_thread(s);
    free_slots(s);
    fc_gpio_close(s->gpio);
    fc_sensor_destroy(s->sensor);
    pthread_cond_destroy(&s->changed);
    pthread_mutex_destroy(&s->render_mu);
    pthread_mutex_destroy(&s->lock);
    free(s);
    cam->impl = NULL;
}

static fc_result sim_formats(fc_camera *cam, fc_camera_format *out, size_t cap, size_t *count)
{
    sim_cam *s = impl(cam);
    if (cap > 0) {
        out[0] = s->fmt;
    }
    *count = 1;
    return FC_OK;
}

static fc_result sim_ranges(fc_camera *cam, fc_camera_ranges *out)
{
    memset(out, 0, sizeof *out);
    out->exposure_min_us = 1;
    out->exposure_max_us = 60e6;
    out->exposure_step_us = 1;
    out->gain_min = 1;
    out->gain_max = 64;
    out->trigger_modes = FC_TRIGGER_BIT(FC_TRIGGER_FREE_RUN) | FC_TRIGGER_BIT(FC_TRIGGER_EXTERNAL) |
                         FC_TRIGGER_BIT(FC_TRIGGER_PULSE_WIDTH);
    out->max_buffers = 64;
    return FC_OK;
}

static fc_result check_range(fc_camera *cam, double exposure_us, double gain)
{
    fc_camera_ranges r;
    sim_ranges(cam, &r);
    if (exposure_us < r.exposure_min_us || exposure_us > r.exposure_max_us) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "exposure %g µs is outside the camera's range %g .. %g µs",
                              exposure_us, r.exposure_min_us, r.exposure_max_us);
    }
    if (gain < r.gain_min || gain > r.gain_max) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "gain %g is outside the camera's range %g .. %g", gain,
                              r.gain_min, r.gain_max);
    }
    return FC_OK;
}

static fc_result check_trigger(fc_camera *cam, fc_trigger_mode mode)
{
    if (mode != FC_TRIGGER_FREE_RUN && !impl(cam)->sim && !impl(cam)->gpio) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "%s trigger mode needs a simulated controller (attach a gantry "
                              "opened on the 'sim' transport first) or a trigger input line (gpio_line)",
                              fc_trigger_mode_name(mode));
    }
    return FC_OK;
}

static fc_result sim_configure(fc_camera *cam, const fc_camera_config *in, fc_camera_config *applied)
{
    sim_cam *s = impl(cam);
    const fc_sensor_model *m = &s->cfg.sensor;
    if (in->fourcc && in->fourcc != s->fmt.fourcc) {
        char name[8];
        fc_fourcc_name(in->fourcc, name);
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "format %s is not offered; this simulated sensor offers %s "
                              "(its bits option chooses it)",
                              name, s->fmt.name);
    }
    if ((in->width || in->height) && (in->width != (uint32_t)m->width || in->height != (uint32_t)m->height)) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "size %ux%u is not offered; this simulated sensor has "
                              "%dx%d (its width and height options set it)",
                              in->width, in->height, m->width, m->height);
    }
    const double exposure_us = in->exposure_us > 0 ? in->exposure_us : s->exposure_us; /* 0: keep the current */
    fc_result rc = check_range(cam, exposure_us, in->gain);
    if (rc == FC_OK) {
        rc = check_trigger(cam, in->trigger);
    }
    if (rc != FC_OK) {
        return rc;
    }
    free_slots(s);
    const size_t n = (size_t)m->width * (size_t)m->height;
    s->slots = calloc(in->buffers, sizeof *s->slots);
    if (!s->slots) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory");
    }
    s->nslots = in->buffers;
    for (uint32_t i = 0; i < s->nslots; i++) {
        s->slots[i].pixels = malloc(n * fc_format_sample_bytes(&s->fmt));
        s->slots[i].irradiance = malloc(n * sizeof(double));
        if (!s->slots[i].pixels || !s->slots[i].irradiance) {
            free_slots(s);
            return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory for %u frames of %dx%d", in->buffers, m->width,
                                  m->height);
        }
    }
    s->trigger = in->trigger;
    s->exposure_us = exposure_us;
    s->gain = in->gain;
    s->late_us = in->late_us;
    applied->exposure_us = exposure_us;
    applied->fourcc = s->fmt.fourcc;
    applied->width = (uint32_t)m->width;
    applied->height = (uint32_t)m->height;
    return FC_OK;
}

static fc_result sim_set_exposure(fc_camera *cam, double exposure_us)
{
    sim_cam *s = impl(cam);
    fc_result rc = check_range(cam, exposure_us, s->gain);
    pthread_mutex_lock(&s->lock);
    if (rc == FC_OK) {
        s->exposure_us = exposure_us; /* pulses claimed from now on */
    }
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static fc_result sim_set_gain(fc_camera *cam, double gain)
{
    sim_cam *s = impl(cam);
    fc_result rc = check_range(cam, s->exposure_us, gain);
    pthread_mutex_lock(&s->lock);
    if (rc == FC_OK) {
        s->gain = gain;
    }
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static fc_result sim_set_trigger(fc_camera *cam, fc_trigger_mode mode)
{
    fc_result rc = check_trigger(cam, mode);
    if (rc != FC_OK) {
        return rc;
    }
    sim_cam *s = impl(cam);
    pthread_mutex_lock(&s->lock);
    if (s->trigger == FC_TRIGGER_FREE_RUN && mode != FC_TRIGGER_FREE_RUN && s->sim) {
        s->next_pulse = fcsim_trigger_count(s->sim); /* serve only pulses fired from now on */
    }
    s->trigger = mode;
    pthread_mutex_unlock(&s->lock);
    return FC_OK;
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* A pixel in the shadow of the aperture's edge can come out of the forward model's quadrature a few ulps below
 * zero (the default scene at head (0, ±10) mm: −4e-11 e⁻/s against a peak of 1.3e9); a sensor receives no negative
 * light, so such round-off is zero. Anything larger stays, and the sensor model rejects it. */
static void zero_round_off(double *irradiance, size_t n)
{
    double peak = 0;
    for (size_t p = 0; p < n; p++) {
        peak = fabs(irradiance[p]) > peak ? fabs(irradiance[p]) : peak;
    }
    for (size_t p = 0; p < n; p++) {
        if (irradiance[p] < 0 && irradiance[p] >= -1e-12 * peak) {
            irradiance[p] = 0;
        }
    }
}

/* Render a claimed slot's frame (its info holds head, exposure, gain and sequence): FC_OK, or a failure described
 * in err. Runs without s->lock, under s->render_mu. */
static fc_result render(sim_cam *s, sim_slot *slot, char *err, size_t errlen)
{
    const fc_sim_camera_config *c = &s->cfg;
    const fc_sensor_model *m = &c->sensor;
    const fc_camera_frame_info *info = &slot->info;
    const size_t n = (size_t)m->width * (size_t)m->height;
    const double *head_mm = info->head_mm;
    const fc_scan_geometry g = {.h = c->scene.filter_h_mm,
                                .d = c->scene.d_mm,
                                .x0 = c->scene.origin_mm[0] + c->scene.axis_sign[0] * head_mm[c->scene.axis_x],
                                .y0 = c->scene.origin_mm[1] + c->scene.axis_sign[1] * head_mm[c->scene.axis_y],
                                .nx = 1,
                                .ny = 1,
                                .pitch_x = m->pitch_x_mm,
                                .pitch_y = m->pitch_y_mm,
                                .width = m->width,
                                .height = m->height};
    const fc_source *src = c->scene.source ? c->scene.source : &s->default_source;
    const fc_head_filter *filter = c->scene.filter ? c->scene.filter : &s->default_filter;
    uint64_t noise_index = info->sequence;
    fc_result rc = c->scene.render ? c->scene.render(c->scene.render_user, g.x0, g.y0, info->exposure_us,
                                                     slot->irradiance, n, &noise_index)
                                   : fc_forward_image(src, &g, 0, 0, filter, &c->scene.forward, slot->irradiance, n);
    if (rc != FC_OK) {
        snprintf(err, errlen, "the %s failed at head (%g, %g) mm: %s",
                 c->scene.render ? "render hook" : "forward model", g.x0, g.y0, fc_result_message(rc));
        return rc;
    }
    if (c->scene.irradiance_scale != 1.0) {
        for (size_t p = 0; p < n; p++) {
            slot->irradiance[p] *= c->scene.irradiance_scale;
        }
    }
    zero_round_off(slot->irradiance, n);
    if (c->output_irradiance) {
        float *out = slot->pixels;
        for (size_t p = 0; p < n; p++) {
            out[p] = (float)slot->irradiance[p];
        }
    } else if (s->fmt.sample == FC_SAMPLE_U16) {
        rc = fc_sensor_expose(s->sensor, slot->irradiance, n, info->exposure_us, info->gain, noise_index, slot->pixels,
                              n);
    } else {
        /* 8-bit ADC: expose into 16 bits in place, then narrow (values are < 256). */
        uint16_t *wide = malloc(n * sizeof *wide);
        if (!wide) {
            snprintf(err, errlen, "out of memory");
            return FC_ERR_NO_MEMORY;
        }
        rc = fc_sensor_expose(s->sensor, slot->irradiance, n, info->exposure_us, info->gain, noise_index, wide, n);
        uint8_t *out = slot->pixels;
        for (size_t p = 0; p < n; p++) {
            out[p] = (uint8_t)wide[p];
        }
        free(wide);
    }
    if (rc != FC_OK) {
        snprintf(err, errlen, "the sensor model rejected the frame (irradiance not finite and >= 0?): %s",
                 fc_result_message(rc));
    }
    return rc;
}

static int slot_in(const sim_cam *s, enum slot_state state)
{
    int best = -1;
    for (uint32_t i = 0; i < s->nslots; i++) {
        if (s->slots[i].state == state && (best < 0 || s->slots[i].order < s->slots[best].order)) {
            best = (int)i;
        }
    }
    return best; /* the oldest slot in that state, −1 none */
}

/* Under s->lock: a free slot for the next frame (its sequence, the drops before it, what it is exposed with), or
 * −1 and one more drop when every buffer is claimed, ready or held. */
static int claim(sim_cam *s, const double head_mm[4], double exposure_us)
{
    const int i = slot_in(s, SLOT_FREE);
    if (i < 0) {
        s->dropped_pending++;
        return -1;
    }
    const fc_sensor_model *m = &s->cfg.sensor;
    sim_slot *slot = &s->slots[i];
    fc_camera_frame_info *info = &slot->info;
    memset(info, 0, sizeof *info);
    info->sequence = s->frames++;
    info->dropped_before = s->dropped_pending;
    s->dropped_pending = 0;
    info->exposure_known = 1;
    info->exposure_us = exposure_us;
    info->gain = s->gain;
    info->gain_raw = (int64_t)llround(s->gain * 1000);
    info->black_level = m->black_level_dn;
    info->bits = s->cfg.output_irradiance ? 32 : (uint32_t)m->adc_bits;
    info->white_level = s->cfg.output_irradiance ? 0 : (uint32_t)((1u << m->adc_bits) - 1u);
    info->trigger_index = -1;
    for (int a = 0; a < 4; a++) {
        info->head_mm[a] = head_mm[a];
    }
    slot->state = SLOT_CLAIMED;
    slot->order = s->order_counter++;
    slot->seen_ns = mono_ns();
    return i;
}

static void current_head(sim_cam *s, double head_mm[4])
{
    memset(head_mm, 0, 4 * sizeof *head_mm);
    if (!s->sim) {
        head_mm[s->cfg.scene.axis_x] = s->cfg.head_mm[0];
        head_mm[s->cfg.scene.axis_y] = s->cfg.head_mm[1];
        return;
    }
    for (unsigned a = 0; a < FCSIM_MAX_AXES; a++) {
        struct fcsim_axis_state st;
        if (fcsim_axis(s->sim, a, &st) == FC_OK) {
            head_mm[a] = st.mm;
        }
    }
}

/* Under s->lock: every trigger pulse that has ended and was not yet seen claims a buffer or is dropped. Called by
 * the render thread, and by dequeue and release first, so that a pulse meets the queue as it was when it ended. */
static void claim_pulses(sim_cam *s)
{
    if (!s->sim || s->gpio || s->trigger == FC_TRIGGER_FREE_RUN) {
        return;
    }
    const uint64_t fired = fcsim_trigger_count(s->sim);
    while (s->next_pulse < fired) {
        struct fcsim_trigger_pulse p;
        int got = fcsim_trigger_log(s->sim, s->next_pulse, &p, 1);
        if (got == FC_ERR_RANGE) { /* older than the simulator keeps: lost */
            s->dropped_pending++;
            s->next_pulse++;
            continue;
        }
        if (got != 1 || p.end_us == 0) {
            break; /* still high: the exposure has not ended yet */
        }
        if (s->drop_injected > 0) { /* an injected fault: this pulse finds no buffer */
            s->drop_injected--;
            s->dropped_pending++;
            s->next_pulse++;
            continue;
        }
        const double exposure = s->trigger == FC_TRIGGER_PULSE_WIDTH ? (double)(p.end_us - p.start_us) : s->exposure_us;
        const int i = claim(s, p.start_mm, exposure);
        if (i >= 0) {
            fc_camera_frame_info *info = &s->slots[i].info;
            info->trigger_index = (int64_t)s->next_pulse;
            info->controller_time_valid = 1;
            info->controller_us = p.device_start_us;
            info->controller_bound_us = 0; /* the simulator knows the edge exactly */
            int64_t host_us = 0;
            if (s->gantry && fc_gantry_device_to_host(s->gantry, p.device_start_us, &host_us, NULL) == 0) {
                info->timestamp_ns = host_us * 1000;
            } else {
                info->timestamp_ns = mono_ns();
            }
            pthread_cond_broadcast(&s->changed);
        }
        s->next_pulse++;
    }
}

/* The controller's trigger log has no notification: the render thread looks again this often. */
#define POLL_NS 500000
static struct timespec mono_after(int64_t ns)
{
    const int64_t t = mono_ns() + ns;
    return (struct timespec){.tv_sec = t / 1000000000, .tv_nsec = t % 1000000000};
}

/* The longest wait for a trigger input edge: how soon the render thread sees that it must stop. */
#define GPIO_POLL_MS 20

/* Under s->lock: edges read from the trigger input line. A rising edge notes the head; the falling edge after it
 * ends the pulse, which claims a buffer (or is dropped) as a controller's pulse does in claim_pulses. */
static void gpio_pulses(sim_cam *s, const fc_gpio_edge *e, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        if (e[k].rising) {
            s->gpio_high = 1;
            s->gpio_rise_ns = (int64_t)e[k].timestamp_ns;
            current_head(s, s->gpio_rise_head);
            continue;
        }
        if (!s->gpio_high) {
            continue; /* the end of a pulse that began before the camera looked */
        }
        s->gpio_high = 0;
        const uint64_t pulse = s->gpio_pulses++;
        if (s->trigger == FC_TRIGGER_FREE_RUN) {
            continue;
        }
        if (s->drop_injected > 0) { /* an injected fault: this pulse finds no buffer */
            s->drop_injected--;
            s->dropped_pending++;
            continue;
        }
        const double width_us = (double)((int64_t)e[k].timestamp_ns - s->gpio_rise_ns) * 1e-3;
        const int i = claim(s, s->gpio_rise_head, s->trigger == FC_TRIGGER_PULSE_WIDTH ? width_us : s->exposure_us);
        if (i < 0) {
            continue;
        }
        fc_camera_frame_info *info = &s->slots[i].info;
        info->trigger_index = (int64_t)pulse;
        info->timestamp_ns = s->gpio_rise_ns;
        if (s->gantry) {
            info->controller_time_valid =
                fc_camera_host_to_controller(s->gantry, info->timestamp_ns, &info->controller_us,
                                             &info->controller_bound_us) == 0;
        }
        pthread_cond_broadcast(&s->changed);
    }
}

/* Under s->lock (released while waiting): the render thread's wait for the next trigger pulse. */
static void wait_for_pulses(sim_cam *s)
{
    if (!s->gpio) {
        const struct timespec until = mono_after(POLL_NS);
        pthread_cond_timedwait(&s->changed, &s->lock, &until);
        return;
    }
    pthread_mutex_unlock(&s->lock);
    fc_gpio_edge e[16];
    size_t n = 0;
    const fc_result rc = fc_gpio_read_edges(s->gpio, GPIO_POLL_MS, e, 16, &n);
    pthread_mutex_lock(&s->lock);
    if (rc == FC_OK) {
        gpio_pulses(s, e, n);
        return;
    }
    if (s->render_rc == FC_OK) {
        s->render_rc = rc;
        snprintf(s->render_err, sizeof s->render_err, "reading the trigger input line %s: %s", s->cfg.gpio_line,
                 fc_result_message(rc));
    }
    const struct timespec until = mono_after(POLL_NS);
    pthread_cond_timedwait(&s->changed, &s->lock, &until);
}

static void *render_main(void *arg)
{
    sim_cam *s = arg;
    pthread_mutex_lock(&s->lock);
    while (!s->render_stop) {
        claim_pulses(s);
        const int i = slot_in(s, SLOT_CLAIMED);
        if (i < 0) {
            wait_for_pulses(s);
            continue;
        }
        pthread_mutex_unlock(&s->lock);
        char err[FC_CAMERA_ERR_MAX] = "";
        pthread_mutex_lock(&s->render_mu);
        const fc_result rc = render(s, &s->slots[i], err, sizeof err);
        pthread_mutex_unlock(&s->render_mu);
        pthread_mutex_lock(&s->lock);
        claim_pulses(s); /* pulses that ended meanwhile meet the queue before this frame can be taken */
        if (rc == FC_OK) {
            s->slots[i].state = SLOT_READY;
        } else {
            s->slots[i].state = SLOT_FREE;
            if (s->render_rc == FC_OK) {
                s->render_rc = rc;
                snprintf(s->render_err, sizeof s->render_err, "%s", err);
            }
        }
        pthread_cond_broadcast(&s->changed);
    }
    pthread_mutex_unlock(&s->lock);
    return NULL;
}

static void stop_render_thread(sim_cam *s)
{
    if (!s->render_running) {
        return;
    }
    pthread_mutex_lock(&s->lock);
    s->render_stop = 1;
    pthread_cond_broadcast(&s->changed);
    pthread_mutex_unlock(&s->lock);
    pthread_join(s->render_thread, NULL);
    s->render_running = 0;
}

/* Under s->lock, or before a thread shares the camera: the injected unplug, in the V4L2 backend's words for ENODEV. */
static fc_result fail_gone(fc_camera *cam, const char *what)
{
    return fc_camera_fail(cam, FC_ERR_DISCONNECTED,
                          "%s: the camera is gone (unplugged, an injected fault of the simulated camera); "
                          "reconnect it and open it again",
                          what);
}

static fc_result sim_start(fc_camera *cam)
{
    sim_cam *s = impl(cam);
    if (s->gone) {
        return fail_gone(cam, "start");
    }
    pthread_mutex_lock(&s->lock);
    s->frames = 0;
    s->dropped_pending = 0;
    s->woken = 0;
    s->render_rc = FC_OK;
    s->next_pulse = s->sim ? fcsim_trigger_count(s->sim) : 0;
    for (uint32_t i = 0; i < s->nslots; i++) {
        if (s->slots[i].state != SLOT_HELD) {
            s->slots[i].state = SLOT_FREE;
        }
    }
    s->render_stop = 0;
    s->gpio_high = 0;
    pthread_mutex_unlock(&s->lock);
    fc_gpio_edge stale[16];
    size_t n = 0;
    while (s->gpio && fc_gpio_read_edges(s->gpio, 0, stale, 16, &n) == FC_OK && n > 0) {
        /* pulses from before the start are not frames */
    }
    if (s->sim || s->gpio) {
        if (pthread_create(&s->render_thread, NULL, render_main, s) != 0) {
            return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "cannot start the render thread");
        }
        s->render_running = 1;
    }
    return FC_OK;
}

static fc_result sim_stop(fc_camera *cam)
{
    sim_cam *s = impl(cam);
    stop_render_thread(s);
    pthread_mutex_lock(&s->lock);
    for (uint32_t i = 0; i < s->nslots; i++) {
        if (s->slots[i].state != SLOT_HELD) {
            s->slots[i].state = SLOT_FREE; /* made but not taken: discarded */
        }
    }
    pthread_mutex_unlock(&s->lock);
    return FC_OK;
}

/* Under s->lock: give the oldest ready frame to the caller, judged late against its exposure's end. */
static void hand_out(sim_cam *s, int i, fc_camera_frame *out)
{
    const fc_sensor_model *m = &s->cfg.sensor;
    sim_slot *slot = &s->slots[i];
    slot->state = SLOT_HELD;
    out->data = slot->pixels;
    out->width = (uint32_t)m->width;
    out->height = (uint32_t)m->height;
    out->sample = s->fmt.sample;
    out->stride = (size_t)m->width * fc_format_sample_bytes(&s->fmt);
    out->bytes = out->stride * (size_t)m->height;
    out->zero_copy = 1;
    out->slot = (uint32_t)i;
    out->format = s->fmt;
    out->info = slot->info;
    /* The exposure ended at the mapped trigger edge plus the exposure, and no later than when that was seen (the
     * simulated controller's clock need not keep pace with the host's). */
    const int64_t mapped_end = slot->info.timestamp_ns + (int64_t)llround(slot->info.exposure_us * 1000.0);
    const int64_t end_ns = mapped_end < slot->seen_ns ? mapped_end : slot->seen_ns;
    out->info.late = mono_ns() - end_ns > (int64_t)s->late_us * 1000;
    s->last_irradiance = slot->irradiance;
    if (s->unplug_left > 0 && --s->unplug_left == 0) {
        s->gone = 1; /* this was the last frame: the next dequeue finds the camera gone */
    }
}

/* Free run: a frame rendered now, at the head's current position. */
static fc_result dequeue_free_run(fc_camera *cam, fc_camera_frame *out)
{
    sim_cam *s = impl(cam);
    int i = slot_in(s, SLOT_READY);
    if (i < 0) {
        double head[4];
        current_head(s, head);
        const uint32_t dropped = s->dropped_pending;
        i = claim(s, head, s->exposure_us);
        if (i < 0) {
            s->dropped_pending = dropped; /* not a lost frame: the caller holds them all */
            return fc_camera_fail(cam, FC_ERR_STATE,
                                  "every buffer is held by the caller: release frames before "
                                  "waiting for more");
        }
        fc_camera_frame_info *info = &s->slots[i].info;
        info->timestamp_ns = mono_ns();
        if (s->gantry) {
            info->controller_time_valid =
                fc_camera_host_to_controller(s->gantry, info->timestamp_ns, &info->controller_us,
                                             &info->controller_bound_us) == 0;
        }
        char err[FC_CAMERA_ERR_MAX] = "";
        pthread_mutex_lock(&s->render_mu);
        const fc_result rc = render(s, &s->slots[i], err, sizeof err);
        pthread_mutex_unlock(&s->render_mu);
        if (rc != FC_OK) {
            s->slots[i].state = SLOT_FREE;
            return fc_camera_fail(cam, rc, "%s", err);
        }
        s->slots[i].seen_ns = mono_ns(); /* made on demand: its exposure is the render */
    }
    hand_out(s, i, out);
    return FC_OK;
}

static fc_result sim_dequeue(fc_camera *cam, int timeout_ms, fc_camera_frame *out)
{
    sim_cam *s = impl(cam);
    fc_result rc;
    pthread_mutex_lock(&s->lock);
    if (s->gone) {
        rc = fail_gone(cam, "while streaming");
        pthread_mutex_unlock(&s->lock);
        return rc;
    }
    if (s->trigger == FC_TRIGGER_FREE_RUN) {
        rc = dequeue_free_run(cam, out);
        pthread_mutex_unlock(&s->lock);
        return rc;
    }
    const int64_t deadline = timeout_ms < 0 ? INT64_MAX : mono_ns() + (int64_t)timeout_ms * 1000000;
    for (;;) {
        claim_pulses(s);
        if (s->render_rc != FC_OK) {
            rc = fc_camera_fail(cam, s->render_rc, "%s", s->render_err);
            s->render_rc = FC_OK;
            break;
        }
        const int i = slot_in(s, SLOT_READY);
        if (i >= 0) {
            hand_out(s, i, out);
            rc = FC_OK;
            break;
        }
        if (slot_in(s, SLOT_FREE) < 0 && slot_in(s, SLOT_CLAIMED) < 0) {
            rc = fc_camera_fail(cam, FC_ERR_STATE,
                                "every buffer is held by the caller: release frames before "
                                "waiting for more");
            break;
        }
        if (s->woken) {
            s->woken = 0;
            rc = fc_camera_fail(cam, FC_ERR_INTERRUPTED, "interrupted while waiting for a trigger");
            break;
        }
        const int64_t now = mono_ns();
        if (now >= deadline) {
            rc = fc_camera_fail(cam, FC_ERR_TIMEOUT,
                                "no trigger pulse within %d ms: fire the controller's trigger "
                                "(TRIGGER command, `filtercam gantry trigger`)",
                                timeout_ms);
            break;
        }
        /* Wake for the render thread's frames, and at least every millisecond for an interrupt (an async-safe flag). */
        const struct timespec until = mono_after(deadline - now < 1000000 ? deadline - now : 1000000);
        pthread_cond_timedwait(&s->changed, &s->lock, &until);
    }
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static fc_result sim_release(fc_camera *cam, uint32_t slot)
{
    sim_cam *s = impl(cam);
    pthread_mutex_lock(&s->lock);
    claim_pulses(s); /* a pulse that ended while this buffer was held found the queue full */
    fc_result rc = FC_OK;
    if (slot >= s->nslots || s->slots[slot].state != SLOT_HELD) {
        rc = fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "buffer %u is not held by the caller", slot);
    } else {
        s->slots[slot].state = SLOT_FREE;
        pthread_cond_broadcast(&s->changed);
    }
    pthread_mutex_unlock(&s->lock);
    return rc;
}

static void sim_interrupt(fc_camera *cam)
{
    impl(cam)->woken = 1;
}

static fc_result sim_attach(fc_camera *cam, struct fc_gantry *gantry)
{
    sim_cam *s = impl(cam);
    if (s->render_running) {
        return fc_camera_fail(cam, FC_ERR_STATE, "attach the controller before start (the render thread follows it)");
    }
    if (!gantry) {
        s->gantry = NULL;
        return FC_OK;
    }
    struct fcsim *sim = fc_transport_sim_handle(fc_gantry_transport(gantry));
    if (!sim) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED,
                              "the simulated camera follows only an in-process simulated "
                              "controller: open the gantry with transport 'sim'");
    }
    s->sim = sim;
    s->gantry = gantry;
    s->next_pulse = fcsim_trigger_count(sim);
    return FC_OK;
}

static const fc_camera_ops k_sim_ops = {
    .destroy = sim_destroy,
    .formats = sim_formats,
    .ranges = sim_ranges,
    .configure = sim_configure,
    .set_exposure = sim_set_exposure,
    .set_gain = sim_set_gain,
    .set_trigger = sim_set_trigger,
    .start = sim_start,
    .stop = sim_stop,
    .dequeue = sim_dequeue,
    .release = sim_release,
    .interrupt = sim_interrupt,
    .attach = sim_attach,
};

/* The default scene: a cos-law LED 200 mm in front of S seen through an open 10 mm aperture. */
static fc_result default_scene(sim_cam *s)
{
    const fc_pose pose = {.centre = {0, 0, 200}, .normal = {0, 0, -1}, .rotation = 0};
    fc_result rc = fc_source_led(&s->default_source, &pose, 1.0, 2.0, 1e-3);
    if (rc == FC_OK) {
        rc = fc_filter_open(0.5, &s->default_profile);
    }
    s->default_filter =
        (fc_head_filter){.fx = &s->default_profile, .fy = NULL, .scaling = FC_FILTER_TRANSMISSION, .kappa = 1.0};
    return rc;
}

static fc_result open_sim(fc_camera *cam, struct fcsim *sim, const fc_sim_camera_config *cfg)
{
    sim_cam *s = calloc(1, sizeof *s);
    if (!s) {
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "out of memory");
    }
    pthread_condattr_t ca;
    int ok = pthread_condattr_init(&ca) == 0;
    ok = ok && pthread_condattr_setclock(&ca, CLOCK_MONOTONIC) == 0;
    if (!ok || pthread_mutex_init(&s->lock, NULL) != 0) {
        free(s);
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "cannot create a mutex");
    }
    if (pthread_mutex_init(&s->render_mu, NULL) != 0) {
        pthread_mutex_destroy(&s->lock);
        free(s);
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "cannot create a mutex");
    }
    if (pthread_cond_init(&s->changed, &ca) != 0) {
        pthread_mutex_destroy(&s->render_mu);
        pthread_mutex_destroy(&s->lock);
        free(s);
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "cannot create a condition variable");
    }
    pthread_condattr_destroy(&ca);
    cam->ops = &k_sim_ops;
    cam->impl = s;
    cam->backend_times_frames = 1;
    s->cfg = *cfg;
    s->sim = sim;
    s->exposure_us = 10000;
    s->gain = 1;
    if (default_scene(s) != FC_OK) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "default scene is invalid");
    }
    if (cfg->scene.axis_x >= FCSIM_MAX_AXES || cfg->scene.axis_y >= FCSIM_MAX_AXES) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT, "scene axes must be 0..%u", FCSIM_MAX_AXES - 1);
    }
    if (!(cfg->scene.filter_h_mm > 0) || !(cfg->scene.d_mm > 0) || !isfinite(cfg->scene.irradiance_scale) ||
        cfg->scene.irradiance_scale <= 0) {
        return fc_camera_fail(cam, FC_ERR_INVALID_ARGUMENT,
                              "scene: filter_h_mm, d_mm and irradiance_scale must be "
                              "positive");
    }
    char err[FC_CAMERA_ERR_MAX] = "";
    fc_result rc = fc_sensor_create(&cfg->sensor, &s->sensor, err, sizeof err);
    if (rc != FC_OK) {
        return fc_camera_fail(cam, rc, "%s", err[0] ? err : fc_result_message(rc));
    }
    if (cfg->gpio_line[0]) { /* the trigger input: an input line with edges, fc_gpio's STROBE role */
        fc_gpio_config gc = {.consumer = "filtercam-sim-camera"};
        gc.lines[FC_GPIO_STROBE] = (fc_gpio_line_config){.chip = cfg->gpio_chip, .line = cfg->gpio_line};
        if ((rc = fc_gpio_open(&gc, &s->gpio, err, sizeof err)) != FC_OK) {
            return fc_camera_fail(cam, rc, "trigger input line: %s", err);
        }
    }
    const int bits = cfg->sensor.adc_bits;
    const uint32_t fourcc = cfg->output_irradiance ? v4l2_fourcc('F', 'C', 'F', '1')
                            : bits == 8            ? V4L2_PIX_FMT_GREY
                            : bits == 10           ? V4L2_PIX_FMT_Y10
                            : bits == 12           ? V4L2_PIX_FMT_Y12
                            : bits == 14           ? V4L2_PIX_FMT_Y14
                                                   : V4L2_PIX_FMT_Y16;
    fc_format_lookup(fourcc, &s->fmt);
    s->fmt.width_min = s->fmt.width_max = (uint32_t)cfg->sensor.width;
    s->fmt.height_min = s->fmt.height_max = (uint32_t)cfg->sensor.height;
    snprintf(cam->desc.name, sizeof cam->desc.name, "simulated %dx%d %d-bit sensor", cfg->sensor.width,
             cfg->sensor.height, bits);
    snprintf(cam->desc.driver, sizeof cam->desc.driver, "sim");
    snprintf(cam->desc.bus, sizeof cam->desc.bus, "seed %llu", (unsigned long long)cfg->sensor.seed);
    return FC_OK;
}

fc_result fc_camera_sim_open_uri(fc_camera *cam, const char *options)
{
    fc_sim_camera_config cfg;
    fc_sim_camera_config_default(&cfg);
    parse_ctx ctx = {&cfg, cam};
    fc_result rc = fc_camera_parse_options(cam, options, sim_option, &ctx);
    if (rc != FC_OK) {
        return rc;
    }
    return open_sim(cam, NULL, &cfg);
}

fc_result fc_camera_open_sim(struct fcsim *sim, const fc_sim_camera_config *cfg, fc_camera **out, char *err,
                             size_t errlen)
{
    if (!cfg || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *out = NULL;
    fc_camera *cam = fc_camera_new(NULL, FC_CAMERA_SIM, "sim:");
    if (!cam) {
        return FC_ERR_NO_MEMORY;
    }
    fc_result rc = open_sim(cam, sim, cfg);
    if (rc != FC_OK) {
        fc_camera_copy_err(err, errlen, cam->err);
        if (cam->impl) {
            sim_destroy(cam);
        }
        fc_camera_free(cam);
        return rc;
    }
    *out = cam;
    return FC_OK;
}

const fc_sensor *fc_camera_sim_sensor(const fc_camera *cam)
{
    return cam && cam->ops == &k_sim_ops ? ((const sim_cam *)cam->impl)->sensor : NULL;
}

fc_result fc_camera_sim_set_render(fc_camera *cam, fc_sim_render_fn fn, void *user)
{
    if (!cam || cam->ops != &k_sim_ops) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    sim_cam *s = impl(cam);
    if (cam->streaming) {
        return fc_camera_fail(cam, FC_ERR_STATE, "set the render hook while the camera is stopped");
    }
    s->cfg.scene.render = fn;
    s->cfg.scene.render_user = user;
    return FC_OK;
}

fc_result fc_camera_sim_drop_pulses(fc_camera *cam, uint32_t count)
{
    if (!cam || cam->ops != &k_sim_ops) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    sim_cam *s = impl(cam);
    pthread_mutex_lock(&s->lock);
    s->drop_injected += count;
    pthread_mutex_unlock(&s->lock);
    return FC_OK;
}

fc_result fc_camera_sim_unplug_after(fc_camera *cam, uint32_t frames)
{
    if (!cam || cam->ops != &k_sim_ops) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    sim_cam *s = impl(cam);
    pthread_mutex_lock(&s->lock);
    s->unplug_left = frames;
    s->gone = frames == 0;
    pthread_mutex_unlock(&s->lock);
    return FC_OK;
}

const double *fc_camera_sim_last_irradiance(const fc_camera *cam)
{
    return cam && cam->ops == &k_sim_ops ? ((const sim_cam *)cam->impl)->last_irradiance : NULL;
}
