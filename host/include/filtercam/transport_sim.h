/* SPDX-License-Identifier: MIT */
/* The in-process simulator transport (library filtercam_sim): libfiltercam's transport interface over an fcsim
 * controller in this process. Kept out of libfiltercam so that its users do not carry the simulator. */
#ifndef FILTERCAM_TRANSPORT_SIM_H
#define FILTERCAM_TRANSPORT_SIM_H

#include "filtercam/transport.h"

#ifdef __cplusplus
extern "C" {
#endif

struct fcsim;
struct fc_safety;

/**
 * Attach to an in-process simulated controller created by the caller (fcsim_create), which stays the
 * caller's: it must outlive the transport. The transport drives the simulator (fcsim_run) from its read
 * and write calls; the caller may observe it and inject faults concurrently (fcsim serialises calls).
 * Errors: FC_ERR_NO_DEVICE (simulated device not attached), FC_ERR_NO_MEMORY.
 */
FC_API fc_result fc_transport_open_sim(struct fcsim *sim, fc_transport **out);

/** Open the safety channel (filtercam/safety.h) to an in-process simulator the caller owns (it must outlive the
 *  channel): the second client of a simulator in this process. Errors: FC_ERR_INVALID_ARGUMENT, FC_ERR_NO_MEMORY. */
FC_API fc_result fc_safety_open_sim(struct fcsim *sim, struct fc_safety **out);

/** The simulator behind a sim transport (owned or borrowed), NULL for other backends. */
FC_API struct fcsim *fc_transport_sim_handle(fc_transport *t);

/**
 * Make the specs "sim" (a new in-process simulator owned by the transport, virtual clock faster than real time)
 * and "sim:realtime" (the same, clock following CLOCK_MONOTONIC) available to fc_transport_open_spec and so to
 * fc_gantry_open. Idempotent and thread-safe. Errors: FC_ERR_CAPACITY if the spec table is full.
 */
FC_API fc_result fc_transport_sim_register(void);

#ifdef __cplusplus
}
#endif
#endif
