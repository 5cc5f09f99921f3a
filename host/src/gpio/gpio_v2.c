/* fc_gpio's backend on libgpiod 2.x (the v2 API).
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "errmsg.h"
#include "gpio/gpio_backend.h"
#include "gpio/gpio_wait.h"

#define EDGE_BATCH 16

struct gpio_line {
    struct gpiod_chip *chip;
    struct gpiod_line_request *req;
    struct gpiod_edge_event_buffer *events;
    unsigned int offset;
};

const char *gpio_backend_name(void)
{
    return "libgpiod 2";
}

fc_result gpio_backend_chip_label(const char *path, char *label, size_t len)
{
    struct gpiod_chip *chip = gpiod_chip_open(path);
    if (!chip) {
        return FC_ERR_NO_DEVICE;
    }
    struct gpiod_chip_info *info = gpiod_chip_get_info(chip);
    fc_result r = FC_ERR_NO_DEVICE;
    if (info) {
        snprintf(label, len, "%s", gpiod_chip_info_get_label(info));
        gpiod_chip_info_free(info);
        r = FC_OK;
    }
    gpiod_chip_close(chip);
    return r;
}

/* The request of one line with the settings of `mode`; NULL with errno set on failure. */
static struct gpiod_line_request *request_line(struct gpiod_chip *chip, unsigned int offset, const char *consumer,
                                               gpio_mode mode, int active_low)
{
    struct gpiod_line_settings *s = gpiod_line_settings_new();
    struct gpiod_line_config *lc = gpiod_line_config_new();
    struct gpiod_request_config *rc = gpiod_request_config_new();
    struct gpiod_line_request *req = NULL;
    if (s && lc && rc) {
        int ok = gpiod_line_settings_set_direction(s, mode == GPIO_MODE_OUTPUT ? GPIOD_LINE_DIRECTION_OUTPUT
                                                                               : GPIOD_LINE_DIRECTION_INPUT) == 0;
        gpiod_line_settings_set_active_low(s, active_low != 0);
        if (mode == GPIO_MODE_OUTPUT) {
            ok = ok && gpiod_line_settings_set_output_value(s, GPIOD_LINE_VALUE_INACTIVE) == 0;
        }
        if (mode == GPIO_MODE_EDGES) {
            ok = ok && gpiod_line_settings_set_edge_detection(s, GPIOD_LINE_EDGE_BOTH) == 0;
            ok = ok && gpiod_line_settings_set_event_clock(s, GPIOD_LINE_CLOCK_MONOTONIC) == 0;
        }
        ok = ok && gpiod_line_config_add_line_settings(lc, &offset, 1, s) == 0;
        gpiod_request_config_set_consumer(rc, consumer);
        if (ok) {
            req = gpiod_chip_request_lines(chip, rc, lc);
        }
    } else {
        errno = ENOMEM;
    }
    const int e = errno;
    gpiod_request_config_free(rc);
    gpiod_line_config_free(lc);
    gpiod_line_settings_free(s);
    errno = e;
    return req;
}

fc_result gpio_backend_request(const char *path, const char *name, const char *consumer, gpio_mode mode, int active_low,
                               gpio_line **out, char *err, size_t errlen)
{
    gpio_line *l = calloc(1, sizeof *l);
    if (!l) {
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for a GPIO line");
    }
    l->chip = gpiod_chip_open(path);
    if (!l->chip) {
        const int e = errno;
        free(l);
        return gpio_fail_chip_open(path, e, err, errlen);
    }
    const int offset = gpiod_chip_get_line_offset_from_name(l->chip, name);
    if (offset < 0) {
        const int e = errno;
        gpio_backend_release(l);
        return gpio_fail_line_name(path, name, e, err, errlen);
    }
    l->offset = (unsigned int)offset;
    l->req = request_line(l->chip, l->offset, consumer, mode, active_low);
    if (!l->req) {
        const int e = errno;
        gpio_backend_release(l);
        return gpio_fail_request(path, name, e, err, errlen);
    }
    if (mode == GPIO_MODE_EDGES) {
        /* Non-blocking reads, so that a wake-up without an event cannot block past the caller's timeout. */
        const int fd = gpiod_line_request_get_fd(l->req);
        l->events = gpiod_edge_event_buffer_new(EDGE_BATCH);
        if (!l->events || fd < 0 || fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK) != 0) {
            const int e = l->events ? errno : ENOMEM;
            gpio_backend_release(l);
            return fc_fail(err, errlen, gpio_errno_result(e), "cannot configure the events of line \"%s\": %s", name,
                           strerror(e));
        }
    }
    *out = l;
    return FC_OK;
}

fc_result gpio_backend_set(gpio_line *l, int active)
{
    const enum gpiod_line_value v = active ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE;
    return gpiod_line_request_set_value(l->req, l->offset, v) == 0 ? FC_OK : gpio_errno_result(errno);
}

fc_result gpio_backend_get(gpio_line *l, int *active)
{
    const enum gpiod_line_value v = gpiod_line_request_get_value(l->req, l->offset);
    if (v == GPIOD_LINE_VALUE_ERROR) {
        return gpio_errno_result(errno);
    }
    *active = v == GPIOD_LINE_VALUE_ACTIVE;
    return FC_OK;
}

fc_result gpio_backend_read_edges(gpio_line *l, int32_t timeout_ms, fc_gpio_edge *edges, size_t cap, size_t *n)
{
    *n = 0;
    gpio_deadline dl;
    gpio_deadline_start(&dl, timeout_ms);
    for (;;) {
        struct timespec ts;
        const int64_t wait_ns = gpio_deadline_left(&dl, &ts) ? (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec : -1;
        const int w = gpiod_line_request_wait_edge_events(l->req, wait_ns);
        if (w < 0 && errno != EINTR) {
            return gpio_errno_result(errno);
        }
        if (w > 0) {
            while (*n < cap) {
                const size_t want = cap - *n < EDGE_BATCH ? cap - *n : EDGE_BATCH;
                const int got = gpiod_line_request_read_edge_events(l->req, l->events, want);
                if (got < 0) {
                    if (errno == EAGAIN) {
                        break; /* woken without an event */
                    }
                    return gpio_errno_result(errno);
                }
                for (int i = 0; i < got; ++i) {
                    struct gpiod_edge_event *ev = gpiod_edge_event_buffer_get_event(l->events, (unsigned long)i);
                    edges[(*n)++] =
                        (fc_gpio_edge){.timestamp_ns = gpiod_edge_event_get_timestamp_ns(ev),
                                       .rising = gpiod_edge_event_get_event_type(ev) == GPIOD_EDGE_EVENT_RISING_EDGE,
                                       .seqno = (uint32_t)gpiod_edge_event_get_line_seqno(ev)};
                }
                if ((size_t)got < want) {
                    break;
                }
            }
            if (*n > 0) {
                return FC_OK;
            }
        }
        if (gpio_deadline_passed(&dl)) {
            return FC_OK;
        }
    }
}

void gpio_backend_release(gpio_line *l)
{
    if (!l) {
        return;
    }
    gpiod_edge_event_buffer_free(l->events);
    if (l->req) {
        gpiod_line_request_release(l->req);
    }
    if (l->chip) {
        gpiod_chip_close(l->chip);
    }
    free(l);
}
