/* SPDX-License-Identifier: MIT */
/* One simulated controller reached over one of the three paths, with a side channel to observe and fault it. */
#ifndef FCSIM_HARNESS_SIMPATH_H
#define FCSIM_HARNESS_SIMPATH_H

#include <sys/types.h>

#include "fcsim/client.h"
#include "fcsim/sim.h"
#include "filtercam/gantry.h"
#include "filtercam/transport_sim.h"

/*
 * inproc  fcsim in this process, gantry over fc_transport_open_sim;
 * socket  a filtercam-sim daemon started here, gantry over "socket:PATH";
 * usb     run under sim/umockdev/run.py, which serves the daemon's controller as a USB device: gantry over
 *         libusb ("usb"); the daemon's socket (FILTERCAM_SIM_SOCKET) is the side channel.
 * The side channel (fcsim_* in process, fcsim_client_* otherwise) observes the head and injects faults.
 */
typedef enum simpath_kind { PATH_INPROC, PATH_SOCKET, PATH_USB } simpath_kind;

typedef struct simpath {
    simpath_kind kind;
    struct fcsim *sim;
    struct fcsim_client *cli;
    char sock[108];
    char flash[64];
    pid_t daemon;
} simpath;

/* Start the simulator for `kind` (daemon = the filtercam-sim executable for PATH_SOCKET). 0 or -1. */
int simpath_start(simpath *p, simpath_kind kind, const char *daemon);

/* Open a gantry session to it with heartbeats every hb_ms (0: none). */
int simpath_open(simpath *p, int hb_ms, fc_gantry **g);

/* Stop the simulator (and the daemon). */
void simpath_stop(simpath *p);

/* Side channel: the same calls as fcsim_* (see fcsim/sim.h). */
int sp_info(simpath *p, struct fcsim_info *info);
int sp_axis(simpath *p, unsigned axis, struct fcsim_axis_state *out);
int sp_inject(simpath *p, const char *spec);
int sp_advance(simpath *p, uint64_t us);
int sp_trigger_count(simpath *p, uint64_t *n);
int sp_trigger_log(simpath *p, uint64_t first, struct fcsim_trigger_pulse *out, size_t cap);
int sp_io(simpath *p, struct fcsim_io_state *io);
int sp_set_input(simpath *p, unsigned input, bool value);

/* The path's name for messages. */
const char *simpath_name(const simpath *p);

#endif
