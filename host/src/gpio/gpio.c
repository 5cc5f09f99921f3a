/* fc_gpio: the head's roles over one libgpiod backend — chips found by path, name or label, lines by name, outputs
 * inactive at open and close, the relay behind the interlock, strobe edges and their matching to frames.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "filtercam/gpio.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "errmsg.h"
#include "gpio/gpio_backend.h"

static const char *const role_names[FC_GPIO_ROLE_COUNT] = {"trigger", "strobe", "relay", "interlock"};
static const gpio_mode role_modes[FC_GPIO_ROLE_COUNT] = {GPIO_MODE_OUTPUT, GPIO_MODE_EDGES, GPIO_MODE_OUTPUT,
                                                         GPIO_MODE_INPUT};

struct fc_gpio {
    gpio_line *lines[FC_GPIO_ROLE_COUNT];
};

const char *fc_gpio_backend(void)
{
    return gpio_backend_name();
}

/* The device path of a chip given as a path, a chip name (gpiochipN) or a label (searched among /dev/gpiochip*). */
static fc_result resolve_chip(const char *chip, char *path, size_t len)
{
    if (chip[0] == '/') {
        snprintf(path, len, "%s", chip);
        return FC_OK;
    }
    if (strncmp(chip, "gpiochip", 8) == 0) {
        snprintf(path, len, "/dev/%s", chip);
        return FC_OK;
    }
    DIR *dir = opendir("/dev");
    if (!dir) {
        return FC_ERR_NO_DEVICE;
    }
    fc_result r = FC_ERR_NO_DEVICE;
    for (struct dirent *de; r != FC_OK && (de = readdir(dir)) != NULL;) {
        if (strncmp(de->d_name, "gpiochip", 8) != 0) {
            continue;
        }
        char label[64];
        snprintf(path, len, "/dev/%s", de->d_name);
        if (gpio_backend_chip_label(path, label, sizeof label) == FC_OK && strcmp(label, chip) == 0) {
            r = FC_OK;
        }
    }
    closedir(dir);
    return r;
}

fc_result fc_gpio_open(const fc_gpio_config *cfg, fc_gpio **out, char *err, size_t errlen)
{
    if (!cfg || !out) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "GPIO configuration and result are required");
    }
    *out = NULL;
    fc_gpio *g = calloc(1, sizeof *g);
    if (!g) {
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for the GPIO lines");
    }
    const char *consumer = cfg->consumer ? cfg->consumer : "filtercam";
    int configured = 0;
    for (int role = 0; role < FC_GPIO_ROLE_COUNT; ++role) {
        const fc_gpio_line_config *lc = &cfg->lines[role];
        if (!lc->line) {
            continue;
        }
        configured++;
        char path[512], why[512] = ""; /* a /dev entry's name can be 255 bytes */
        fc_result r = lc->chip ? resolve_chip(lc->chip, path, sizeof path) : FC_ERR_INVALID_ARGUMENT;
        if (r == FC_OK) {
            r = gpio_backend_request(path, lc->line, consumer, role_modes[role], lc->active_low, &g->lines[role], why,
                                     sizeof why);
        } else {
            snprintf(why, sizeof why, "no GPIO chip \"%s\" (give a path, a gpiochipN name or a label)",
                     lc->chip ? lc->chip : "(none)");
        }
        if (r != FC_OK) {
            fc_gpio_close(g);
            return fc_fail(err, errlen, r, "GPIO %s line: %s", role_names[role], why);
        }
    }
    if (!configured) {
        free(g);
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                       "no GPIO line configured (trigger, strobe, relay, interlock)");
    }
    *out = g;
    return FC_OK;
}

void fc_gpio_close(fc_gpio *g)
{
    if (!g) {
        return;
    }
    for (int role = 0; role < FC_GPIO_ROLE_COUNT; ++role) {
        if (!g->lines[role]) {
            continue;
        }
        if (role_modes[role] == GPIO_MODE_OUTPUT) {
            (void)gpio_backend_set(g->lines[role], 0); /* light off, idle */
        }
        gpio_backend_release(g->lines[role]);
    }
    free(g);
}

static fc_result line_of(fc_gpio *g, fc_gpio_role role, int output, gpio_line **l)
{
    if (!g) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if ((unsigned)role >= FC_GPIO_ROLE_COUNT) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (!g->lines[role] || (role_modes[role] == GPIO_MODE_OUTPUT) != output) {
        return FC_ERR_STATE;
    }
    *l = g->lines[role];
    return FC_OK;
}

fc_result fc_gpio_set(fc_gpio *g, fc_gpio_role role, int active)
{
    gpio_line *l;
    fc_result r = line_of(g, role, 1, &l);
    return r == FC_OK ? gpio_backend_set(l, active) : r;
}

fc_result fc_gpio_get(fc_gpio *g, fc_gpio_role role, int *active)
{
    if (!active) {
        return FC_ERR_NULL_ARGUMENT;
    }
    gpio_line *l;
    fc_result r = line_of(g, role, 0, &l);
    return r == FC_OK ? gpio_backend_get(l, active) : r;
}

fc_result fc_gpio_trigger_pulse(fc_gpio *g, uint32_t width_us)
{
    fc_result r = fc_gpio_set(g, FC_GPIO_TRIGGER, 1);
    if (r != FC_OK) {
        return r;
    }
    const struct timespec w = {.tv_sec = width_us / 1000000, .tv_nsec = (long)(width_us % 1000000) * 1000};
    int s;
    while ((s = clock_nanosleep(CLOCK_MONOTONIC, 0, &w, NULL)) == EINTR) {
    }
    const fc_result off = fc_gpio_set(g, FC_GPIO_TRIGGER, 0);
    return s != 0 ? FC_ERR_IO : off;
}

fc_result fc_gpio_light(void *user, int on)
{
    fc_gpio *g = user;
    if (!g) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (on && g->lines[FC_GPIO_INTERLOCK]) {
        int closed = 0;
        fc_result r = gpio_backend_get(g->lines[FC_GPIO_INTERLOCK], &closed);
        if (r != FC_OK) {
            return r;
        }
        if (!closed) {
            return FC_ERR_STATE; /* the enclosure is open: the light stays off */
        }
    }
    return fc_gpio_set(g, FC_GPIO_RELAY, on);
}

fc_result fc_gpio_read_edges(fc_gpio *g, int32_t timeout_ms, fc_gpio_edge *edges, size_t cap, size_t *n)
{
    if (!edges || !n) {
        return FC_ERR_NULL_ARGUMENT;
    }
    *n = 0;
    if (!g) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (!g->lines[FC_GPIO_STROBE]) {
        return FC_ERR_STATE;
    }
    if (cap == 0) {
        return FC_ERR_CAPACITY;
    }
    return gpio_backend_read_edges(g->lines[FC_GPIO_STROBE], timeout_ms, edges, cap, n);
}

fc_result fc_gpio_match_frames(const fc_gpio_edge *edges, size_t n_edges, const uint64_t *frame_ns, size_t n_frames,
                               int64_t offset_ns, int64_t tolerance_ns, int64_t *edge_of_frame, size_t *matched)
{
    if ((!edges && n_edges) || (!frame_ns && n_frames) || (!edge_of_frame && n_frames) || !matched) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (tolerance_ns < 0) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t i = 1; i < n_edges; ++i) {
        if (edges[i].timestamp_ns < edges[i - 1].timestamp_ns) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    for (size_t f = 1; f < n_frames; ++f) {
        if (frame_ns[f] < frame_ns[f - 1]) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    /* Both ascending: one pass, each frame takes the nearest later-unused rising edge in its window. */
    size_t e = 0;
    *matched = 0;
    for (size_t f = 0; f < n_frames; ++f) {
        edge_of_frame[f] = -1;
        const int64_t want = (int64_t)frame_ns[f] - offset_ns;
        while (e < n_edges && (!edges[e].rising || (int64_t)edges[e].timestamp_ns < want - tolerance_ns)) {
            e++;
        }
        int64_t best = -1, best_d = 0;
        for (size_t k = e; k < n_edges && (int64_t)edges[k].timestamp_ns <= want + tolerance_ns; ++k) {
            if (!edges[k].rising) {
                continue;
            }
            const int64_t d = llabs((int64_t)edges[k].timestamp_ns - want);
            if (best < 0 || d < best_d) {
                best = (int64_t)k;
                best_d = d;
            }
        }
        if (best >= 0) {
            edge_of_frame[f] = best;
            e = (size_t)best + 1;
            (*matched)++;
        }
    }
    return FC_OK;
}
