/* GPIO lines of a camera head driven by the host (e.g. a Raspberry Pi): camera trigger output, camera strobe input
 * with timestamped edges, light-source power relay, safety interlock input — through libgpiod (1.6 or 2.x, chosen
 * at build time from pkg-config; the same API either way). docs/gpio.md.
 * SPDX-License-Identifier: MIT
 *
 * Each role names its chip and its line by NAME (as the device tree or the board's gpio-line-names give them), so a
 * configuration survives renumbering: chip is a path ("/dev/gpiochip0"), a chip name ("gpiochip0") or a chip label
 * ("pinctrl-bcm2711"); line is the line's name ("GPIO17"). Each role holds its own line request (and chip handle).
 * Edge timestamps are the kernel's, on CLOCK_MONOTONIC (as camera frame timestamps, so edges match frames).
 */
#ifndef FILTERCAM_GPIO_H
#define FILTERCAM_GPIO_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** What a line does for the head. */
typedef enum fc_gpio_role {
    FC_GPIO_TRIGGER = 0,   /**< output: active starts a camera exposure */
    FC_GPIO_STROBE = 1,    /**< input with edge events: the camera's exposure (flash/strobe) output */
    FC_GPIO_RELAY = 2,     /**< output: active powers the light source */
    FC_GPIO_INTERLOCK = 3, /**< input: active while the enclosure is closed (safe to switch the light on) */
    FC_GPIO_ROLE_COUNT
} fc_gpio_role;

/** Where one role's line is. A role with line == NULL is not used. */
typedef struct fc_gpio_line_config {
    const char *chip; /**< path, chip name or chip label */
    const char *line; /**< line name */
    int active_low;   /**< 1: the line's active level is low */
} fc_gpio_line_config;

/** The head's lines, indexed by fc_gpio_role. */
typedef struct fc_gpio_config {
    fc_gpio_line_config lines[FC_GPIO_ROLE_COUNT];
    const char *consumer; /**< shown by gpioinfo as the lines' user (NULL: "filtercam") */
} fc_gpio_config;

/** The opened lines. */
typedef struct fc_gpio fc_gpio;

/** "libgpiod 1.6" (v1 API) or "libgpiod 2" (v2 API): the generation this library was built with. */
FC_API const char *fc_gpio_backend(void);

/** Request every configured line: outputs start inactive (the relay off, the trigger idle). Errors name the role,
 *  chip and line: FC_ERR_NO_DEVICE (no such chip, or no line of that name on it), FC_ERR_ACCESS, FC_ERR_BUSY (the
 *  line is used by another program), FC_ERR_INVALID_ARGUMENT (no role configured). Nothing stays requested on
 *  failure. */
FC_API fc_result fc_gpio_open(const fc_gpio_config *cfg, fc_gpio **out, char *err, size_t errlen);

/** Release the lines (outputs return to inactive first). NULL is ignored. */
FC_API void fc_gpio_close(fc_gpio *g);

/** Set an output role (TRIGGER or RELAY) active (1) or inactive (0). FC_ERR_STATE if the role is not configured
 *  or is an input. */
FC_API fc_result fc_gpio_set(fc_gpio *g, fc_gpio_role role, int active);

/** Read an input role's (STROBE or INTERLOCK) logical level into *active. */
FC_API fc_result fc_gpio_get(fc_gpio *g, fc_gpio_role role, int *active);

/** A trigger pulse of width_us microseconds, timed by the host (jitter of a few tens of µs: for exposures timed
 *  in hardware use the controller's trigger command). */
FC_API fc_result fc_gpio_trigger_pulse(fc_gpio *g, uint32_t width_us);

/** The light-source relay, as a calibration light callback (user = the fc_gpio): refuses to switch the light on
 *  (FC_ERR_STATE) while a configured interlock reads open. */
FC_API fc_result fc_gpio_light(void *user, int on);

/** One edge of the strobe input. */
typedef struct fc_gpio_edge {
    uint64_t timestamp_ns; /**< kernel timestamp, CLOCK_MONOTONIC */
    uint32_t rising;       /**< 1: inactive → active, 0: active → inactive */
    uint32_t seqno;        /**< the kernel's sequence number of the event on this line (0 where libgpiod 1.6) */
} fc_gpio_edge;

/** Read strobe edges: waits up to timeout_ms (0: do not wait, < 0: forever) for the first, then returns every
 *  edge already queued, at most cap, in *n. *n = 0 after the timeout. */
FC_API fc_result fc_gpio_read_edges(fc_gpio *g, int32_t timeout_ms, fc_gpio_edge *edges, size_t cap, size_t *n);

/** Match frames to strobe edges: frame f (timestamp frame_ns[f], ascending) takes the unused rising edge e
 *  (ascending) nearest to frame_ns[f] − offset_ns within ±tolerance_ns; edge_of_frame[f] = e or −1. Returns the
 *  number of frames matched in *matched. Frames without an edge were not exposed by a strobe pulse (or the edge was
 *  lost); edges without a frame are frames the camera dropped. */
FC_API fc_result fc_gpio_match_frames(const fc_gpio_edge *edges, size_t n_edges, const uint64_t *frame_ns,
                                      size_t n_frames, int64_t offset_ns, int64_t tolerance_ns, int64_t *edge_of_frame,
                                      size_t *matched);

#ifdef __cplusplus
}
#endif
#endif
