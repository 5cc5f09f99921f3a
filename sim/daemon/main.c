/* filtercam-sim: serve simulated controllers on a Unix socket (sim/SOCKET.md) until SIGINT / SIGTERM.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "args.h"
#include "fcsim/sim.h"
#include "listener.h"
#include "loop.h"

static volatile sig_atomic_t stop_signal = 0;

static void on_signal(int sig)
{
    stop_signal = sig;
}

static int create_sims(const struct args *a, struct fcsim **sims)
{
    uint32_t uids[ARGS_MAX_CONTROLLERS][3];
    for (unsigned i = 0; i < a->controllers; i++) {
        struct fcsim_config cfg;
        fcsim_config_default(&cfg, i);
        cfg.axes = a->axes;
        cfg.clock = a->realtime ? FCSIM_CLOCK_REALTIME : FCSIM_CLOCK_FAST;
        cfg.flash_path = i < a->n_flash ? a->flash[i] : NULL;
        cfg.faults = a->faults;
        cfg.seed = a->seed + i;
        if (i < a->n_serial && fcsim_uid_from_serial(a->serial[i], cfg.uid) != FC_OK) {
            return -1;
        }
        memcpy(uids[i], cfg.uid, sizeof uids[i]);
        for (unsigned j = 0; j < i; j++) {
            if (memcmp(uids[i], uids[j], sizeof uids[i]) != 0) {
                continue;
            }
            fprintf(stderr,
                    "filtercam-sim: error: controllers %u and %u would have the same serial number %08X%08X%08X\n", j,
                    i, (unsigned)uids[i][0], (unsigned)uids[i][1], (unsigned)uids[i][2]);
            return -1;
        }
        int rc = fcsim_create(&cfg, &sims[i]);
        if (rc == FC_OK) {
            continue;
        }
        bool sys = rc == FC_ERR_IO;
        fprintf(stderr, "filtercam-sim: error: controller %u%s%s%s: %s%s%s\n", i, cfg.flash_path ? " (flash '" : "",
                cfg.flash_path ? cfg.flash_path : "", cfg.flash_path ? "')" : "", fc_result_message(rc),
                sys ? ": " : "", sys ? strerror(errno) : "");
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    struct args a;
    enum args_result ar = args_parse(argc, argv, &a);
    if (ar == ARGS_EXIT_OK) {
        return 0;
    }
    if (ar != ARGS_RUN) {
        return 2;
    }

    struct fcsim *sims[ARGS_MAX_CONTROLLERS] = {0};
    int status = 1;
    struct listener lis;
    bool listening = false;
    if (create_sims(&a, sims) != 0) {
        goto out;
    }

    /* Block the stop signals; the loop unblocks them only inside ppoll, so none is lost between checks. */
    sigset_t block, old;
    sigemptyset(&block);
    sigaddset(&block, SIGINT);
    sigaddset(&block, SIGTERM);
    if (sigprocmask(SIG_BLOCK, &block, &old) != 0) {
        goto out;
    }
    struct sigaction sa = {.sa_handler = on_signal};
    sigemptyset(&sa.sa_mask);
    if (sigaction(SIGINT, &sa, NULL) != 0 || sigaction(SIGTERM, &sa, NULL) != 0) {
        goto out;
    }
    signal(SIGPIPE, SIG_IGN);

    char err[256];
    if (listener_open(&lis, a.socket, err, sizeof err) != 0) {
        fprintf(stderr, "filtercam-sim: error: %s\n", err);
        goto out;
    }
    listening = true;
    if (!a.quiet) {
        printf("filtercam-sim: listening on %s (%u controller%s, %s clock)\n", a.socket, a.controllers,
               a.controllers == 1 ? "" : "s", a.realtime ? "real-time" : "fast");
        fflush(stdout);
    }
    status = loop_run(lis.fd, sims, a.controllers, a.realtime, &old, &stop_signal) == 0 ? 0 : 1;

out:
    if (listening) {
        listener_close(&lis);
    }
    for (unsigned i = 0; i < a.controllers; i++) {
        fcsim_destroy(sims[i]);
    }
    return status;
}
