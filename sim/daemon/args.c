/* args: getopt_long parsing of filtercam-sim's options with one-line errors.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "args.h"

#include <errno.h>
#include <getopt.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fcsim/client.h"
#include "fcsim/sim.h"

static const char usage[] =
    "usage: filtercam-sim [options]\n"
    "Serve simulated filtercam gantry controllers (the real firmware core on simulated hardware) on a Unix socket.\n"
    "\n"
    "  --socket PATH      socket to create, mode 0600 (default: $FILTERCAM_SIM_SOCKET, else\n"
    "                     $XDG_RUNTIME_DIR/filtercam-sim.sock, else /tmp/filtercam-sim-UID.sock)\n"
    "  --controllers N    number of controllers, 1..16 (default: 1, or the number of --serial / --flash)\n"
    "  --axes N           axes per controller, 2..4 (default 3)\n"
    "  --flash FILE       flash image of controller i for the i-th --flash (configuration survives restarts);\n"
    "                     without it a controller's flash lives in RAM\n"
    "  --serial S         USB serial number (1..24 hex digits) of controller i for the i-th --serial\n"
    "  --realtime         virtual time follows CLOCK_MONOTONIC (default: fast, event-driven)\n"
    "  --faults SPEC      fault plan applied to every controller, e.g. 'drop=0.05,corrupt=0.01,unplug@2s'\n"
    "                     (see docs/simulator.md)\n"
    "  --seed N           seed of the fault generator (default 1)\n"
    "  --quiet            do not print the ready line\n"
    "  --help, --version\n"
    "\n"
    "Once listening it prints 'filtercam-sim: listening on PATH (N controllers)' on stdout. SIGINT / SIGTERM stop it\n"
    "and remove the socket.\n";

__attribute__((format(printf, 1, 2))) static enum args_result bad(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("filtercam-sim: error: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputs(" (see --help)\n", stderr);
    va_end(ap);
    return ARGS_EXIT_USAGE;
}

static int parse_uint(const char *s, unsigned lo, unsigned hi, unsigned *out)
{
    char *end = NULL;
    errno = 0;
    unsigned long v = strtoul(s, &end, 10);
    if (*s == '\0' || *s == '-' || *end != '\0' || errno || v < lo || v > hi) {
        return -1;
    }
    *out = (unsigned)v;
    return 0;
}

enum args_result args_parse(int argc, char **argv, struct args *a)
{
    enum {
        O_SOCKET = 256,
        O_CONTROLLERS,
        O_AXES,
        O_FLASH,
        O_SERIAL,
        O_REALTIME,
        O_FAULTS,
        O_SEED,
        O_QUIET,
        O_HELP,
        O_VERSION
    };
    static const struct option opts[] = {
        {"socket", required_argument, NULL, O_SOCKET}, {"controllers", required_argument, NULL, O_CONTROLLERS},
        {"axes", required_argument, NULL, O_AXES},     {"flash", required_argument, NULL, O_FLASH},
        {"serial", required_argument, NULL, O_SERIAL}, {"realtime", no_argument, NULL, O_REALTIME},
        {"faults", required_argument, NULL, O_FAULTS}, {"seed", required_argument, NULL, O_SEED},
        {"quiet", no_argument, NULL, O_QUIET},         {"help", no_argument, NULL, O_HELP},
        {"version", no_argument, NULL, O_VERSION},     {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    a->axes = 3;
    a->seed = 1;
    bool have_socket = false;
    opterr = 0;
    optind = 1;
    for (;;) {
        int o = getopt_long(argc, argv, "", opts, NULL);
        if (o == -1) {
            break;
        }
        switch (o) {
        case O_SOCKET:
            if (strlen(optarg) == 0 || strlen(optarg) >= sizeof a->socket) {
                return bad("--socket: path empty or longer than %zu bytes", sizeof a->socket - 1);
            }
            strcpy(a->socket, optarg);
            have_socket = true;
            break;
        case O_CONTROLLERS:
            if (parse_uint(optarg, 1, ARGS_MAX_CONTROLLERS, &a->controllers) != 0) {
                return bad("--controllers: '%s' is not a number from 1 to 16", optarg);
            }
            break;
        case O_AXES:
            if (parse_uint(optarg, 2, FCSIM_MAX_AXES, &a->axes) != 0) {
                return bad("--axes: '%s' is not a number from 2 to 4", optarg);
            }
            break;
        case O_FLASH:
            if (a->n_flash >= ARGS_MAX_CONTROLLERS) {
                return bad("--flash: more than %u given", ARGS_MAX_CONTROLLERS);
            }
            if (*optarg == '\0') {
                return bad("--flash: empty file name");
            }
            a->flash[a->n_flash++] = optarg;
            break;
        case O_SERIAL: {
            uint32_t uid[3];
            if (a->n_serial >= ARGS_MAX_CONTROLLERS) {
                return bad("--serial: more than %u given", ARGS_MAX_CONTROLLERS);
            }
            if (fcsim_uid_from_serial(optarg, uid) != FC_OK) {
                return bad("--serial: '%s' is not 1 to 24 hexadecimal digits", optarg);
            }
            a->serial[a->n_serial++] = optarg;
            break;
        }
        case O_REALTIME:
            a->realtime = true;
            break;
        case O_FAULTS: {
            struct fcsim_fault f[64];
            size_t n;
            char err[200];
            if (fcsim_parse_faults(optarg, f, 64, &n, err, sizeof err) != FC_OK) {
                return bad("--faults: %s", err);
            }
            a->faults = optarg;
            break;
        }
        case O_SEED: {
            char *end = NULL;
            errno = 0;
            unsigned long long v = strtoull(optarg, &end, 0);
            if (*optarg == '\0' || *optarg == '-' || *end != '\0' || errno) {
                return bad("--seed: '%s' is not a non-negative integer", optarg);
            }
            a->seed = v;
            break;
        }
        case O_QUIET:
            a->quiet = true;
            break;
        case O_HELP:
            fputs(usage, stdout);
            return ARGS_EXIT_OK;
        case O_VERSION:
            puts("filtercam-sim 0.1.0 (socket protocol 1.0)");
            return ARGS_EXIT_OK;
        default:
            if (optopt) {
                return bad("unknown or incomplete option '%s'", argv[optind - 1]);
            }
            return bad("unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind < argc) {
        return bad("unexpected argument '%s'", argv[optind]);
    }
    unsigned implied = a->n_flash > a->n_serial ? a->n_flash : a->n_serial;
    if (a->controllers == 0) {
        a->controllers = implied ? implied : 1;
    }
    if (implied > a->controllers) {
        return bad("more --flash / --serial than --controllers");
    }
    for (unsigned i = 0; i < a->n_flash; i++) {
        for (unsigned j = 0; j < i; j++) {
            if (strcmp(a->flash[i], a->flash[j]) == 0) {
                return bad("--flash '%s' given for two controllers", a->flash[i]);
            }
        }
    }
    if (!have_socket && fcsim_client_default_path(a->socket, sizeof a->socket) != FC_OK) {
        return bad("the default socket path is too long; give --socket");
    }
    return ARGS_RUN;
}
