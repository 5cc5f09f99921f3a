/* SPDX-License-Identifier: MIT */
/* One typed call per request of the protocol's message table (checks before sending are in gantry_request.c), and
 * the heartbeat setting. Calls down only: requests (gantry_request.c); IDENTIFY, which starts a new session, is in
 * gantry_session.c, the supervisor that calls these. */
#include <string.h>

#include "common/monotime.h"
#include "device/gantry_internal.h"

/* Send req; on success check that the reply has the expected id. */
static int call(fc_gantry *g, fcp_msg_t *req, fcp_msg_t *rsp)
{
    if (!g) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    int rc = gantry_request(g, req, rsp, 0);
    if (rc == FC_OK && rsp->id != fcp_msg_info(req->id)->reply) {
        return gantry_fail(FC_ERR_PROTOCOL, NULL, "the controller answered with an unexpected message");
    }
    return rc;
}

/* Requests answered by ACK. */
static int call_ack(fc_gantry *g, fcp_msg_t *req, fcp_ack_msg_t *ack)
{
    fcp_msg_t rsp;
    int rc = call(g, req, &rsp);
    if (rc == FC_OK && ack) {
        *ack = rsp.u.ack;
    }
    return rc;
}

#define REQ(var, ID)                                                                                                   \
    fcp_msg_t var;                                                                                                     \
    fcp_msg_init(&var, FCP_MSG_##ID, 0)

fc_result fc_gantry_get_status(fc_gantry *g, fcp_status_rsp_msg_t *out)
{
    REQ(req, GET_STATUS);
    fcp_msg_t rsp;
    int rc = call(g, &req, &rsp);
    if (rc == FC_OK && out) {
        *out = rsp.u.status_rsp;
    }
    return rc;
}

fc_result fc_gantry_configure_axis(fc_gantry *g, const fcp_configure_axis_msg_t *cfg, fcp_ack_msg_t *ack)
{
    if (!cfg) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    REQ(req, CONFIGURE_AXIS);
    req.u.configure_axis = *cfg;
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_home(fc_gantry *g, uint8_t axis_mask, fcp_ack_msg_t *ack)
{
    REQ(req, HOME);
    req.u.home.axis_mask = axis_mask;
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_move(fc_gantry *g, const fcp_move_msg_t *move, fcp_move_queued_msg_t *out)
{
    if (!move) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    REQ(req, MOVE);
    req.u.move = *move;
    fcp_msg_t rsp;
    int rc = call(g, &req, &rsp);
    if (rc == FC_OK && out) {
        *out = rsp.u.move_queued;
    }
    return rc;
}

fc_result fc_gantry_stop(fc_gantry *g, fcp_ack_msg_t *ack)
{
    REQ(req, STOP);
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_estop(fc_gantry *g, fcp_ack_msg_t *ack)
{
    REQ(req, ESTOP);
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_clear_fault(fc_gantry *g, fcp_ack_msg_t *ack)
{
    REQ(req, CLEAR_FAULT);
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_trigger(fc_gantry *g, uint32_t width_us, uint16_t count, uint32_t interval_us, fcp_ack_msg_t *ack)
{
    REQ(req, TRIGGER);
    req.u.trigger = (fcp_trigger_msg_t){.width_us = width_us, .count = count, .interval_us = interval_us};
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_set_aux(fc_gantry *g, uint8_t mask, uint8_t value, fcp_aux_state_msg_t *out)
{
    REQ(req, SET_AUX);
    req.u.set_aux = (fcp_set_aux_msg_t){.mask = mask, .value = value};
    fcp_msg_t rsp;
    int rc = call(g, &req, &rsp);
    if (rc == FC_OK && out) {
        *out = rsp.u.aux_state;
    }
    return rc;
}

fc_result fc_gantry_get_aux(fc_gantry *g, fcp_aux_state_msg_t *out)
{
    REQ(req, GET_AUX);
    fcp_msg_t rsp;
    int rc = call(g, &req, &rsp);
    if (rc == FC_OK && out) {
        *out = rsp.u.aux_state;
    }
    return rc;
}

fc_result fc_gantry_heartbeat(fc_gantry *g, uint16_t timeout_ms, fcp_ack_msg_t *ack)
{
    REQ(req, HEARTBEAT);
    req.u.heartbeat.timeout_ms = timeout_ms;
    return call_ack(g, &req, ack);
}

/* CONFIG_READ and CONFIG_WRITE both answer CONFIG_VALUE. */
static int config_value(fc_gantry *g, fcp_msg_t *req, int32_t *value)
{
    fcp_msg_t rsp;
    int rc = call(g, req, &rsp);
    if (rc == FC_OK && value) {
        *value = rsp.u.config_value.value;
    }
    return rc;
}

fc_result fc_gantry_config_read(fc_gantry *g, uint16_t key, int32_t *value)
{
    REQ(req, CONFIG_READ);
    req.u.config_read.key = key;
    return config_value(g, &req, value);
}

fc_result fc_gantry_config_write(fc_gantry *g, uint16_t key, int32_t value, int32_t *in_effect)
{
    REQ(req, CONFIG_WRITE);
    req.u.config_write = (fcp_config_write_msg_t){.key = key, .value = value};
    return config_value(g, &req, in_effect);
}

fc_result fc_gantry_config_save(fc_gantry *g, fcp_ack_msg_t *ack)
{
    REQ(req, CONFIG_SAVE);
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_clock_query(fc_gantry *g, uint64_t *device_us)
{
    REQ(req, CLOCK_QUERY);
    fcp_msg_t rsp;
    int rc = call(g, &req, &rsp);
    if (rc == FC_OK && device_us) {
        *device_us = rsp.u.clock.time_us;
    }
    return rc;
}

fc_result fc_gantry_reboot(fc_gantry *g, fcp_ack_msg_t *ack)
{
    REQ(req, REBOOT);
    req.u.reboot.magic = FCP_REBOOT_MAGIC;
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_detach(fc_gantry *g, fcp_ack_msg_t *ack)
{
    REQ(req, DETACH);
    req.u.detach.magic = FCP_DETACH_MAGIC;
    return call_ack(g, &req, ack);
}

fc_result fc_gantry_set_heartbeat(fc_gantry *g, int interval_ms, int watchdog_ms)
{
    if (!g || interval_ms < 0 || watchdog_ms < -1 || watchdog_ms > 60000) {
        return gantry_fail(FC_ERR_INVALID_ARGUMENT, NULL, NULL);
    }
    pthread_mutex_lock(&g->mu);
    g->heartbeat_ms = interval_ms;
    g->watchdog_ms = watchdog_ms;
    g->next_heartbeat_us = fc_mono_us() + (int64_t)interval_ms * 1000;
    pthread_mutex_unlock(&g->mu);
    return watchdog_ms >= 0 ? fc_gantry_heartbeat(g, (uint16_t)watchdog_ms, NULL) : FC_OK;
}
