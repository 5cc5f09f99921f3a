/* filtercam-sim-gadget: one simulated controller (the firmware core on the simulated HAL) whose own USB stack
 * (firmware/usb) runs on Linux raw_gadget, so a real host stack (dummy_hcd in the VM tier, or a real UDC)
 * enumerates it and talks to it.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "camera_feed.h"
#include "dcd_raw_gadget.h"
#include "fcsim/sim.h"

static const char usage[] =
    "usage: filtercam-sim-gadget [options]\n"
    "Run one simulated filtercam controller whose firmware USB stack is a Linux raw_gadget device.\n"
    "\n"
    "  --serial S         USB serial number, 1..24 hex digits (default: the simulator's controller 0)\n"
    "  --flash FILE       flash image (configuration survives restarts); default: RAM\n"
    "  --faults SPEC      fault plan, e.g. 'unplug@2s,replug@3s' (see docs/simulator.md)\n"
    "  --udc-driver NAME  UDC driver name (default dummy_udc)\n"
    "  --udc-device NAME  UDC device name (default dummy_udc.0)\n"
    "  --camera NODE      a camera on the trigger line: each pulse becomes a frame of the simulated sensor, written\n"
    "                     to this V4L2 output node (v4l2loopback) as Y16, stamped with the pulse's end\n"
    "  --camera-options O the simulated camera's options (as in sim:?O; bits=16 required), e.g. width=64&height=48\n"
    "  --camera-centre X,Y  gantry position (mm) at which the filter centre is on the scene's axis (default 0,0)\n"
    "  --help\n"
    "\n"
    "Prints 'filtercam-sim-gadget: running' once started. SIGUSR1 pulls the USB cable out, the next puts it back\n"
    "in (the firmware keeps running); SIGINT / SIGTERM end it (the device leaves the bus).\n";

static int wake_pipe[2] = {-1, -1};
static volatile sig_atomic_t stop, cable_toggles;

static void on_stop(int sig)
{
    (void)sig;
    stop = 1;
    const char c = 0;
    if (write(wake_pipe[1], &c, 1) < 0) { /* the loop wakes at its next deadline anyway */
    }
}

static void on_cable(int sig)
{
    (void)sig;
    cable_toggles++;
    const char c = 0;
    if (write(wake_pipe[1], &c, 1) < 0) { /* as above */
    }
}

static int fail(const char *msg, const char *detail)
{
    fprintf(stderr, "filtercam-sim-gadget: error: %s%s%s\n", msg, detail ? ": " : "", detail ? detail : "");
    return 2;
}

int main(int argc, char **argv)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    cfg.clock = FCSIM_CLOCK_REALTIME;
    const char *driver = "dummy_udc", *device = "dummy_udc.0";
    const char *camera_node = NULL, *camera_options = "bits=16";
    double camera_centre[2] = {0, 0};
    enum { O_SERIAL = 256, O_FLASH, O_FAULTS, O_DRIVER, O_DEVICE, O_CAMERA, O_CAMERA_OPTIONS, O_CAMERA_CENTRE, O_HELP };
    static const struct option opts[] = {{"serial", required_argument, NULL, O_SERIAL},
                                         {"flash", required_argument, NULL, O_FLASH},
                                         {"faults", required_argument, NULL, O_FAULTS},
                                         {"udc-driver", required_argument, NULL, O_DRIVER},
                                         {"udc-device", required_argument, NULL, O_DEVICE},
                                         {"camera", required_argument, NULL, O_CAMERA},
                                         {"camera-options", required_argument, NULL, O_CAMERA_OPTIONS},
                                         {"camera-centre", required_argument, NULL, O_CAMERA_CENTRE},
                                         {"help", no_argument, NULL, O_HELP},
                                         {NULL, 0, NULL, 0}};
    int c;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case O_SERIAL:
            if (fcsim_uid_from_serial(optarg, cfg.uid) != FC_OK) {
                return fail("--serial wants 1..24 hex digits", optarg);
            }
            break;
        case O_FLASH:
            cfg.flash_path = optarg;
            break;
        case O_FAULTS: {
            char err[160];
            size_t n;
            struct fcsim_fault f[64];
            if (fcsim_parse_faults(optarg, f, 64, &n, err, sizeof err) != FC_OK) {
                return fail("--faults", err);
            }
            cfg.faults = optarg;
            break;
        }
        case O_DRIVER:
            driver = optarg;
            break;
        case O_DEVICE:
            device = optarg;
            break;
        case O_CAMERA:
            camera_node = optarg;
            break;
        case O_CAMERA_OPTIONS:
            camera_options = optarg;
            break;
        case O_CAMERA_CENTRE: {
            char *end = NULL;
            camera_centre[0] = strtod(optarg, &end);
            const bool comma = end != optarg && *end == ',';
            camera_centre[1] = comma ? strtod(end + 1, &end) : 0;
            if (!comma || *end != '\0') {
                return fail("--camera-centre wants X,Y in mm", optarg);
            }
            break;
        }
        case O_HELP:
            fputs(usage, stdout);
            return 0;
        default:
            fputs(usage, stderr);
            return 2;
        }
    }
    if (optind < argc) {
        return fail("unexpected argument", argv[optind]);
    }

    if (pipe2(wake_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
        return fail("pipe", strerror(errno));
    }
    struct sigaction sa = {.sa_handler = on_stop};
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    struct sigaction sc = {.sa_handler = on_cable};
    sigemptyset(&sc.sa_mask);
    sigaction(SIGUSR1, &sc, NULL);

    struct raw_gadget *rg = raw_gadget_new(driver, device, wake_pipe[1]);
    if (!rg) {
        return fail("out of memory", NULL);
    }
    struct fcsim *sim = NULL;
    int rc = fcsim_create_on(&cfg, &raw_gadget_ops, rg, &sim);
    if (rc != FC_OK) {
        raw_gadget_free(rg);
        return fail("cannot create the simulated controller", fc_result_message(rc));
    }
    raw_gadget_bind(rg, sim);
    struct camera_feed *feed = NULL;
    if (camera_node) {
        char err[256];
        if (camera_feed_start(sim, camera_node, camera_options, camera_centre, &feed, err, sizeof err) != FC_OK) {
            raw_gadget_free(rg);
            fcsim_destroy(sim);
            return fail("--camera", err);
        }
    }
    printf("filtercam-sim-gadget: running\n");
    fflush(stdout);

    bool plugged = true;
    sig_atomic_t toggles_seen = 0;
    while (!stop) {
        for (; toggles_seen != cable_toggles; toggles_seen++) {
            plugged = !plugged;
            const struct fcsim_fault f = {.kind = plugged ? FCSIM_FAULT_REPLUG : FCSIM_FAULT_UNPLUG,
                                          .at_us = FCSIM_NOW};
            (void)fcsim_inject(sim, &f);
        }
        fcsim_run(sim, 0);
        uint64_t due_ns = 0;
        int timeout_ms = 1000;
        if (fcsim_next_deadline(sim, &due_ns) == FC_OK) {
            struct timespec ts;
            clock_gettime(CLOCK_MONOTONIC, &ts);
            uint64_t now = (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
            uint64_t ms = due_ns > now ? (due_ns - now + 999999u) / 1000000u : 0u;
            timeout_ms = ms < 1000u ? (int)ms : 1000;
        }
        struct pollfd p = {.fd = wake_pipe[0], .events = POLLIN};
        if (poll(&p, 1, timeout_ms) > 0) {
            char buf[64];
            while (read(wake_pipe[0], buf, sizeof buf) > 0) {
            }
        }
    }
    char err[256];
    const bool fed = camera_feed_stop(feed, err, sizeof err) == FC_OK;
    raw_gadget_free(rg); /* leaves the bus before the board goes away */
    fcsim_destroy(sim);
    if (!fed) {
        return fail("the camera feed failed", err);
    }
    return 0;
}
