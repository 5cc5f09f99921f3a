/* SPDX-License-Identifier: MIT */
/* The safety channel to an in-process simulator: the vendor requests of PROTOCOL.md 1.2 handed to fcsim_control. */
#include "device/safety_internal.h"
#include "fcsim/sim.h"
#include "filtercam/transport_sim.h"

static fc_result sim_control(void *ctx, uint8_t rt, uint8_t req, uint16_t value, uint8_t *data, uint16_t len)
{
    struct fcsim_setup setup = {rt, req, value, 0, len};
    uint8_t none[1];
    return fcsim_control(ctx, &setup, data ? data : none);
}

fc_result fc_safety_open_sim(struct fcsim *sim, fc_safety **out)
{
    if (!sim) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return fc_safety_open_backend(sim_control, sim, "in-process simulator (safety channel)", out);
}
