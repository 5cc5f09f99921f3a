/* The libgpiod generation behind fc_gpio: one requested line per handle (gpio_v1.c for libgpiod 1.6, gpio_v2.c
 * for libgpiod 2.x; exactly one is compiled into a build).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_GPIO_BACKEND_H
#define FILTERCAM_GPIO_BACKEND_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/gpio.h"
#include "gpio/gpio_errors.h"

/** How a line is requested. */
typedef enum gpio_mode {
    GPIO_MODE_OUTPUT = 0, /**< output, initially inactive */
    GPIO_MODE_INPUT = 1,  /**< input, level only */
    GPIO_MODE_EDGES = 2   /**< input with both-edge events */
} gpio_mode;

typedef struct gpio_line gpio_line;

/** "libgpiod 1.6" or "libgpiod 2". */
const char *gpio_backend_name(void);

/** The label of the chip at path into label (FC_ERR_NO_DEVICE if it is not a GPIO chip). */
fc_result gpio_backend_chip_label(const char *path, char *label, size_t len);

/** Open the chip at path, find the line called name, request it. err names chip and line. */
fc_result gpio_backend_request(const char *path, const char *name, const char *consumer, gpio_mode mode, int active_low,
                               gpio_line **out, char *err, size_t errlen);

fc_result gpio_backend_set(gpio_line *l, int active);
fc_result gpio_backend_get(gpio_line *l, int *active);

/** Wait up to timeout_ms (< 0: forever) until an event is queued, then read up to cap of them into *n. A wake-up
 *  with nothing to read (poll readiness is only a hint) is not an event: the wait continues to the deadline. */
fc_result gpio_backend_read_edges(gpio_line *l, int32_t timeout_ms, fc_gpio_edge *edges, size_t cap, size_t *n);

/** Release the line and close its chip. */
void gpio_backend_release(gpio_line *l);

#endif
