/* Every GPIO role through the real libgpiod (built for one API generation) against the fake chips of
 * sim/umockdev/run_gpio.py, whose jig wires CAM_TRIGGER → CAM_STROBE, JIG_INTERLOCK → INTERLOCK,
 * LIGHT_RELAY → GPIO6 and EXP_RELAY → EXP_SENSE.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "filtercam/gpio.h"

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static fc_gpio_config head_config(void)
{
    fc_gpio_config c = {.consumer = "filtercam-test"};
    c.lines[FC_GPIO_TRIGGER] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "CAM_TRIGGER"};
    c.lines[FC_GPIO_STROBE] = (fc_gpio_line_config){.chip = "fake-soc", .line = "CAM_STROBE"};       /* by label */
    c.lines[FC_GPIO_RELAY] = (fc_gpio_line_config){.chip = "/dev/gpiochip0", .line = "LIGHT_RELAY"}; /* by path */
    c.lines[FC_GPIO_INTERLOCK] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "INTERLOCK"};
    return c;
}

/* The jig's side: it drives the interlock (as the trigger role) and reads the relay back (as the interlock role). */
static fc_gpio_config jig_config(void)
{
    fc_gpio_config c = {.consumer = "jig"};
    c.lines[FC_GPIO_TRIGGER] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "JIG_INTERLOCK"};
    c.lines[FC_GPIO_INTERLOCK] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "GPIO6"};
    return c;
}

static void test_trigger_strobe(fc_gpio *g)
{
    fc_gpio_edge e[8];
    size_t n = 99;
    EXPECT_OK(fc_gpio_read_edges(g, 0, e, 8, &n));
    EXPECT_EQ(n, 0);
    const uint64_t t0 = now_ns();
    EXPECT_OK(fc_gpio_trigger_pulse(g, 300));
    const uint64_t t1 = now_ns();
    EXPECT_OK(fc_gpio_read_edges(g, 1000, e, 8, &n));
    EXPECT_EQ(n, 2);
    if (n == 2) {
        EXPECT(e[0].rising && !e[1].rising);
        EXPECT(e[0].timestamp_ns >= t0 && e[1].timestamp_ns <= t1);
        EXPECT(e[1].timestamp_ns - e[0].timestamp_ns >= 300000); /* the pulse width */
        /* A frame stamped 2 µs after the rising edge (the sensor's start of exposure) is matched to it. */
        const uint64_t frame = e[0].timestamp_ns + 2000;
        int64_t which = -2;
        size_t matched = 0;
        EXPECT_OK(fc_gpio_match_frames(e, n, &frame, 1, 2000, 500, &which, &matched));
        EXPECT(which == 0 && matched == 1);
    }
    /* Nothing more queued: a wait times out with no edge. */
    const uint64_t w0 = now_ns();
    EXPECT_OK(fc_gpio_read_edges(g, 30, e, 8, &n));
    EXPECT_EQ(n, 0);
    EXPECT(now_ns() - w0 >= 30000000u);
    int level = -1;
    EXPECT_EQ(fc_gpio_get(g, FC_GPIO_STROBE, &level), FC_OK);
    EXPECT_EQ(level, 0);
}

static void test_relay_interlock(fc_gpio *g, fc_gpio *jig)
{
    int level = -1, relay = -1;
    EXPECT_OK(fc_gpio_set(jig, FC_GPIO_TRIGGER, 0)); /* the enclosure opens */
    EXPECT_OK(fc_gpio_get(g, FC_GPIO_INTERLOCK, &level));
    EXPECT_EQ(level, 0);
    EXPECT_EQ(fc_gpio_light(g, 1), FC_ERR_STATE); /* refused: the light stays off */
    EXPECT_OK(fc_gpio_get(jig, FC_GPIO_INTERLOCK, &relay));
    EXPECT_EQ(relay, 0);
    EXPECT_OK(fc_gpio_set(jig, FC_GPIO_TRIGGER, 1)); /* closed */
    EXPECT_OK(fc_gpio_get(g, FC_GPIO_INTERLOCK, &level));
    EXPECT_EQ(level, 1);
    EXPECT_OK(fc_gpio_light(g, 1));
    EXPECT_OK(fc_gpio_get(jig, FC_GPIO_INTERLOCK, &relay));
    EXPECT_EQ(relay, 1);
    EXPECT_OK(fc_gpio_light(g, 0));
    EXPECT_OK(fc_gpio_get(jig, FC_GPIO_INTERLOCK, &relay));
    EXPECT_EQ(relay, 0);
}

/* Active-low: the logical level is inverted on the pin (read back through an active-high input). */
static void test_active_low(void)
{
    fc_gpio_config c = {0};
    c.lines[FC_GPIO_RELAY] = (fc_gpio_line_config){.chip = "fake-expander", .line = "EXP_RELAY", .active_low = 1};
    c.lines[FC_GPIO_INTERLOCK] = (fc_gpio_line_config){.chip = "gpiochip1", .line = "EXP_SENSE"};
    fc_gpio *h = NULL;
    char err[256] = "";
    EXPECT_OK(fc_gpio_open(&c, &h, err, sizeof err));
    if (!h) {
        fprintf(stderr, "active-low: %s\n", err);
        return;
    }
    int pin = -1;
    EXPECT_OK(fc_gpio_get(h, FC_GPIO_INTERLOCK, &pin));
    EXPECT_EQ(pin, 1); /* relay inactive = pin high */
    EXPECT_OK(fc_gpio_light(h, 1));
    EXPECT_OK(fc_gpio_get(h, FC_GPIO_INTERLOCK, &pin));
    EXPECT_EQ(pin, 0);
    fc_gpio_close(h);
}

static void test_errors(void)
{
    char err[256] = "";
    fc_gpio *h = NULL;
    fc_gpio_config c = head_config(); /* the head is open: every line is busy */
    EXPECT_EQ(fc_gpio_open(&c, &h, err, sizeof err), FC_ERR_BUSY);
    EXPECT(strstr(err, "trigger") && strstr(err, "CAM_TRIGGER") && strstr(err, "gpioinfo"));
    EXPECT(h == NULL);

    fc_gpio_config m = {0};
    m.lines[FC_GPIO_TRIGGER] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "GPIO7"};
    m.lines[FC_GPIO_RELAY] = (fc_gpio_line_config){.chip = "gpiochip0", .line = "NO_SUCH_LINE"};
    EXPECT_EQ(fc_gpio_open(&m, &h, err, sizeof err), FC_ERR_NO_DEVICE);
    EXPECT(strstr(err, "relay") && strstr(err, "no line named \"NO_SUCH_LINE\""));
    /* Nothing stays requested after a failed open: GPIO7 is free again. */
    m.lines[FC_GPIO_RELAY].line = NULL;
    EXPECT_OK(fc_gpio_open(&m, &h, err, sizeof err));
    EXPECT_EQ(fc_gpio_set(h, FC_GPIO_RELAY, 1), FC_ERR_STATE); /* not configured */
    int v;
    EXPECT_EQ(fc_gpio_get(h, FC_GPIO_TRIGGER, &v), FC_ERR_STATE); /* an output */
    fc_gpio_close(h);
    h = NULL;

    m.lines[FC_GPIO_TRIGGER].chip = "gpiochip7";
    EXPECT_EQ(fc_gpio_open(&m, &h, err, sizeof err), FC_ERR_NO_DEVICE);
    EXPECT(strstr(err, "/dev/gpiochip7") != NULL);
    m.lines[FC_GPIO_TRIGGER].chip = "no-such-label";
    EXPECT_EQ(fc_gpio_open(&m, &h, err, sizeof err), FC_ERR_NO_DEVICE);
    EXPECT(strstr(err, "no-such-label") != NULL);
    fc_gpio_config none = {0};
    EXPECT_EQ(fc_gpio_open(&none, &h, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
}

int main(void)
{
    fprintf(stderr, "GPIO backend: %s\n", fc_gpio_backend());
    char err[256] = "";
    fc_gpio *g = NULL, *jig = NULL;
    fc_gpio_config hc = head_config(), jc = jig_config();
    EXPECT_OK(fc_gpio_open(&jc, &jig, err, sizeof err));
    if (!jig) {
        fprintf(stderr, "jig: %s\n", err);
    }
    EXPECT_OK(fc_gpio_open(&hc, &g, err, sizeof err));
    if (!g) {
        fprintf(stderr, "head: %s\n", err);
    }
    if (g && jig) {
        test_trigger_strobe(g);
        test_relay_interlock(g, jig);
        test_errors();
        test_active_low();
    }
    fc_gpio_close(g);
    /* Closed lines are free: the head opens again. */
    g = NULL;
    EXPECT_OK(fc_gpio_open(&hc, &g, err, sizeof err));
    fc_gpio_close(g);
    fc_gpio_close(jig);
    TEST_DONE();
}
