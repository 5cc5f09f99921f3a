/* Every GPIO role through the host's libgpiod backend against real kernel lines: gpio-sim in the VM
 * (tests/vm/scenarios/gpio-sim.sh makes one chip labelled "fc-head" with the lines CAM_TRIGGER, CAM_STROBE,
 * LIGHT_RELAY, INTERLOCK, SPARE). gpio-sim shows an output's level in sysfs (sim_gpioN/value) and drives an input
 * by its pull (sim_gpioN/pull), so this program plays the wiring: it reads what the backend drives and pulls what
 * the backend reads. Edges are the kernel's, timestamped on CLOCK_MONOTONIC.
 *
 *     vm_gpio_sim_roles SYSFS_CHIP_DIR     e.g. /sys/devices/platform/gpio-sim.0/gpiochip0
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "filtercam/gpio.h"

enum { TRIGGER_LINE = 0, STROBE_LINE = 1, RELAY_LINE = 2, INTERLOCK_LINE = 3 };

static const char *g_sysfs;

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static int sim_write(int offset, const char *attr, const char *value)
{
    char path[512];
    snprintf(path, sizeof path, "%s/sim_gpio%d/%s", g_sysfs, offset, attr);
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        return -1;
    }
    const int ok = fputs(value, f) >= 0;
    return (fclose(f) == 0 && ok) ? 0 : -1;
}

/* The level gpio-sim holds on a line (an output's driven value, an input's pulled one). */
static int sim_value(int offset)
{
    char path[512], buf[8] = "";
    snprintf(path, sizeof path, "%s/sim_gpio%d/value", g_sysfs, offset);
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        return -1;
    }
    const int ok = fgets(buf, sizeof buf, f) != NULL;
    fclose(f);
    return ok ? (buf[0] == '1') : -1;
}

static int sim_pull(int offset, int up)
{
    return sim_write(offset, "pull", up ? "pull-up" : "pull-down");
}

static fc_gpio_config head_config(int relay_active_low)
{
    fc_gpio_config c = {.consumer = "filtercam-vm"};
    c.lines[FC_GPIO_TRIGGER] = (fc_gpio_line_config){.chip = "fc-head", .line = "CAM_TRIGGER"}; /* by label */
    c.lines[FC_GPIO_STROBE] = (fc_gpio_line_config){.chip = "fc-head", .line = "CAM_STROBE"};
    c.lines[FC_GPIO_RELAY] =
        (fc_gpio_line_config){.chip = "fc-head", .line = "LIGHT_RELAY", .active_low = relay_active_low};
    c.lines[FC_GPIO_INTERLOCK] = (fc_gpio_line_config){.chip = "fc-head", .line = "INTERLOCK"};
    return c;
}

static void test_trigger(fc_gpio *g)
{
    EXPECT_EQ(sim_value(TRIGGER_LINE), 0); /* opened inactive */
    EXPECT_OK(fc_gpio_set(g, FC_GPIO_TRIGGER, 1));
    EXPECT_EQ(sim_value(TRIGGER_LINE), 1);
    EXPECT_OK(fc_gpio_set(g, FC_GPIO_TRIGGER, 0));
    EXPECT_EQ(sim_value(TRIGGER_LINE), 0);
    const uint64_t t0 = now_ns();
    EXPECT_OK(fc_gpio_trigger_pulse(g, 2000));
    EXPECT(now_ns() - t0 >= 2000000u);     /* the pulse lasted its width ... */
    EXPECT_EQ(sim_value(TRIGGER_LINE), 0); /* ... and ended */
}

/* The camera's strobe, played by gpio-sim's pull: each edge arrives once, with the right direction, stamped by the
 * kernel between the moment the pull changed and the moment it was read, with ascending sequence numbers where the
 * backend has them. Each edge is read before the next is made: libgpiod 1.6's uAPI (v1) tells a rising from a
 * falling edge by reading the line after the interrupt, so two edges closer than that read would look alike. */
static void test_strobe(fc_gpio *g)
{
    fc_gpio_edge e[4], one[2];
    size_t n = 99;
    EXPECT_OK(fc_gpio_read_edges(g, 0, one, 2, &n));
    EXPECT_EQ(n, 0);
    for (int i = 0; i < 4; i++) {
        const uint64_t t0 = now_ns();
        EXPECT_OK(sim_pull(STROBE_LINE, i % 2 == 0));
        EXPECT_OK(fc_gpio_read_edges(g, 2000, one, 2, &n));
        const uint64_t t1 = now_ns();
        EXPECT_EQ(n, 1);
        e[i] = n ? one[0] : (fc_gpio_edge){0};
        EXPECT_EQ(e[i].rising, i % 2 == 0);
        EXPECT(e[i].timestamp_ns >= t0 && e[i].timestamp_ns <= t1);
        if (i > 0 && e[i].seqno) {
            EXPECT_EQ(e[i].seqno, e[i - 1].seqno + 1);
        }
    }
    /* Frames stamped 5 µs after each rising edge are matched to them. */
    const uint64_t frames[2] = {e[0].timestamp_ns + 5000, e[2].timestamp_ns + 5000};
    int64_t which[2] = {-2, -2};
    size_t matched = 0;
    EXPECT_OK(fc_gpio_match_frames(e, 4, frames, 2, 5000, 1000, which, &matched));
    EXPECT(matched == 2 && which[0] == 0 && which[1] == 2);
    const uint64_t w0 = now_ns();
    EXPECT_OK(fc_gpio_read_edges(g, 50, one, 2, &n)); /* nothing more: the wait times out */
    EXPECT_EQ(n, 0);
    EXPECT(now_ns() - w0 >= 50000000u);
    int level = -1;
    EXPECT_OK(fc_gpio_get(g, FC_GPIO_STROBE, &level));
    EXPECT_EQ(level, 0);
}

static void test_relay_interlock(fc_gpio *g, int active_low)
{
    int level = -1;
    EXPECT_EQ(sim_value(RELAY_LINE), active_low); /* opened inactive: the light off */
    EXPECT_OK(sim_pull(INTERLOCK_LINE, 0));       /* the enclosure is open */
    EXPECT_OK(fc_gpio_get(g, FC_GPIO_INTERLOCK, &level));
    EXPECT_EQ(level, 0);
    EXPECT_EQ(fc_gpio_light(g, 1), FC_ERR_STATE); /* refused: the light stays off */
    EXPECT_EQ(sim_value(RELAY_LINE), active_low);
    EXPECT_OK(sim_pull(INTERLOCK_LINE, 1)); /* closed */
    EXPECT_OK(fc_gpio_get(g, FC_GPIO_INTERLOCK, &level));
    EXPECT_EQ(level, 1);
    EXPECT_OK(fc_gpio_light(g, 1));
    EXPECT_EQ(sim_value(RELAY_LINE), !active_low);
    EXPECT_OK(fc_gpio_light(g, 0));
    EXPECT_EQ(sim_value(RELAY_LINE), active_low);
}

static void test_errors(void)
{
    char err[256] = "";
    fc_gpio *h = NULL;
    fc_gpio_config c = head_config(0); /* the head is open: its lines are busy */
    EXPECT_EQ(fc_gpio_open(&c, &h, err, sizeof err), FC_ERR_BUSY);
    EXPECT(strstr(err, "CAM_TRIGGER") != NULL);
    EXPECT(h == NULL);
    fc_gpio_config m = {0};
    m.lines[FC_GPIO_TRIGGER] = (fc_gpio_line_config){.chip = "fc-head", .line = "SPARE"};
    m.lines[FC_GPIO_RELAY] = (fc_gpio_line_config){.chip = "fc-head", .line = "NO_SUCH_LINE"};
    EXPECT_EQ(fc_gpio_open(&m, &h, err, sizeof err), FC_ERR_NO_DEVICE);
    EXPECT(strstr(err, "relay") && strstr(err, "NO_SUCH_LINE"));
    m.lines[FC_GPIO_RELAY].line = NULL; /* nothing stayed requested: SPARE is free */
    EXPECT_OK(fc_gpio_open(&m, &h, err, sizeof err));
    fc_gpio_close(h);
    h = NULL;
    m.lines[FC_GPIO_TRIGGER].chip = "no-such-label";
    EXPECT_EQ(fc_gpio_open(&m, &h, err, sizeof err), FC_ERR_NO_DEVICE);
    EXPECT(strstr(err, "no-such-label") != NULL);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s SYSFS_CHIP_DIR (gpio-sim's /sys/devices/platform/gpio-sim.N/gpiochipM)\n", argv[0]);
        return 2;
    }
    g_sysfs = argv[1];
    fprintf(stderr, "GPIO backend: %s\n", fc_gpio_backend());
    for (int active_low = 0; active_low <= 1; active_low++) {
        char err[256] = "";
        fc_gpio *g = NULL;
        fc_gpio_config c = head_config(active_low);
        EXPECT_OK(fc_gpio_open(&c, &g, err, sizeof err));
        if (!g) {
            fprintf(stderr, "open: %s\n", err);
            break;
        }
        EXPECT_OK(sim_pull(STROBE_LINE, 0));
        test_relay_interlock(g, active_low);
        if (!active_low) {
            test_trigger(g);
            test_strobe(g);
            test_errors();
        }
        fc_gpio_close(g);
        EXPECT_EQ(sim_value(RELAY_LINE), 0); /* released: gpio-sim's line falls back to its pull-down */
    }
    TEST_DONE();
}
