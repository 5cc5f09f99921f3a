/* args: the filtercam-sim command line.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_ARGS_H
#define FCSIM_ARGS_H

#include <stdbool.h>
#include <stdint.h>

#define ARGS_MAX_CONTROLLERS 16u

/** Parsed options. */
struct args {
    char socket[108];
    unsigned controllers;
    unsigned axes;
    const char *flash[ARGS_MAX_CONTROLLERS];
    unsigned n_flash;
    const char *serial[ARGS_MAX_CONTROLLERS];
    unsigned n_serial;
    bool realtime;
    const char *faults;
    uint64_t seed;
    bool quiet;
};

/** What the command line asks for. */
enum args_result { ARGS_RUN = 0, ARGS_EXIT_OK = 1, ARGS_EXIT_USAGE = 2 };

/** Parse argv (prints --help / --version text or a one-line error to stdout / stderr). */
enum args_result args_parse(int argc, char **argv, struct args *a);

#endif
