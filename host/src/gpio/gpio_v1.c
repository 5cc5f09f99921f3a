/* fc_gpio's backend on libgpiod 1.6 (the v1 API of Debian bookworm and Raspberry Pi OS).
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "errmsg.h"
#include "gpio/gpio_backend.h"
#include "gpio/gpio_wait.h"

#define EDGE_BATCH 16

struct gpio_line {
    struct gpiod_chip *chip;
    struct gpiod_line *line;
};

const char *gpio_backend_name(void)
{
    return "libgpiod 1.6";
}

fc_result gpio_backend_chip_label(const char *path, char *label, size_t len)
{
    struct gpiod_chip *chip = gpiod_chip_open(path);
    if (!chip) {
        return FC_ERR_NO_DEVICE;
    }
    snprintf(label, len, "%s", gpiod_chip_label(chip));
    gpiod_chip_close(chip);
    return FC_OK;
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
    l->line = gpiod_chip_find_line(l->chip, name);
    if (!l->line) {
        const int e = errno;
        gpio_backend_release(l);
        return gpio_fail_line_name(path, name, e, err, errlen);
    }
    const int types[] = {GPIOD_LINE_REQUEST_DIRECTION_OUTPUT, GPIOD_LINE_REQUEST_DIRECTION_INPUT,
                         GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES};
    const struct gpiod_line_request_config cfg = {.consumer = consumer,
                                                  .request_type = types[mode],
                                                  .flags = active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0};
    if (gpiod_line_request(l->line, &cfg, 0) != 0) {
        const int e = errno;
        l->line = NULL;
        gpio_backend_release(l);
        return gpio_fail_request(path, name, e, err, errlen);
    }
    if (mode == GPIO_MODE_EDGES) {
        /* Non-blocking reads, so that a wake-up without an event cannot block past the caller's timeout. */
        const int fd = gpiod_line_event_get_fd(l->line);
        if (fd < 0 || fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK) != 0) {
            const int e = errno;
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
    return gpiod_line_set_value(l->line, active ? 1 : 0) == 0 ? FC_OK : gpio_errno_result(errno);
}

fc_result gpio_backend_get(gpio_line *l, int *active)
{
    const int v = gpiod_line_get_value(l->line);
    if (v < 0) {
        return gpio_errno_result(errno);
    }
    *active = v;
    return FC_OK;
}

fc_result gpio_backend_read_edges(gpio_line *l, int32_t timeout_ms, fc_gpio_edge *edges, size_t cap, size_t *n)
{
    *n = 0;
    gpio_deadline dl;
    gpio_deadline_start(&dl, timeout_ms);
    for (;;) {
        struct timespec ts;
        const struct timespec *tsp = gpio_deadline_left(&dl, &ts) ? &ts : NULL;
        const int w = gpiod_line_event_wait(l->line, tsp);
        if (w < 0 && errno != EINTR) {
            return gpio_errno_result(errno);
        }
        if (w > 0) {
            struct gpiod_line_event ev[EDGE_BATCH];
            while (*n < cap) {
                const unsigned int want = (unsigned int)(cap - *n < EDGE_BATCH ? cap - *n : EDGE_BATCH);
                const int got = gpiod_line_event_read_multiple(l->line, ev, want);
                if (got < 0) {
                    if (errno == EAGAIN) {
                        break; /* woken without an event */
                    }
                    return gpio_errno_result(errno);
                }
                for (int i = 0; i < got; ++i) {
                    edges[(*n)++] = (fc_gpio_edge){.timestamp_ns = (uint64_t)ev[i].ts.tv_sec * 1000000000u +
                                                                   (uint64_t)ev[i].ts.tv_nsec,
                                                   .rising = ev[i].event_type == GPIOD_LINE_EVENT_RISING_EDGE,
                                                   .seqno = 0};
                }
                if ((unsigned int)got < want) {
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
    if (l->chip) {
        gpiod_chip_close(l->chip); /* releases the requested line too */
    }
    free(l);
}
