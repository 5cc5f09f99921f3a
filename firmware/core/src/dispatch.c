/* dispatch.c — one handler per protocol request (the codec server has already checked ranges and the state).
 * SPDX-License-Identifier: MIT */
#include "fwcore/dispatch.h"

#include <string.h>

#include "fwcore/config_fields.h"
#include "fwcore/core.h"

void dispatch_status(void *ctx, fcp_server_status_t *st)
{
    const struct fw_core *c = ctx;
    st->state = c->sm.state;
    st->queue_depth = motion_queue_depth(c);
    st->queue_free = motion_queue_free(c);
}

uint32_t dispatch_capabilities(const struct hal_ops *hal)
{
    uint32_t cap = 0;
    if (hal->outputs_present & (1u << HAL_OUT_TRIGGER)) {
        cap |= FCP_CAP_CAMERA_TRIGGER;
    }
    if (hal->outputs_present & (((1u << HAL_MAX_AUX_OUT) - 1u) << HAL_OUT_AUX0)) {
        cap |= FCP_CAP_AUX_OUTPUTS;
    }
    if (hal->inputs_present & HAL_IN_INTERLOCK) {
        cap |= FCP_CAP_INTERLOCK_INPUT;
    }
    if (hal->inputs_present & HAL_IN_LIMITS_ALL) {
        cap |= FCP_CAP_LIMIT_SWITCHES;
    }
    if (hal->flags & HAL_FLAG_PERSISTENT) {
        cap |= FCP_CAP_PERSISTENT_CONFIG;
    }
    if (hal->flags & HAL_FLAG_DFU) {
        cap |= FCP_CAP_DFU_DETACH;
    }
    if (hal->flags & HAL_FLAG_SIMULATED) {
        cap |= FCP_CAP_SIMULATED;
    }
    return cap;
}

static void identify(const struct fw_core *c, fcp_identify_rsp_msg_t *r)
{
    const struct hal_ops *h = c->hal;
    r->proto_major = FCP_PROTO_MAJOR;
    r->proto_minor = FCP_PROTO_MINOR;
    r->fw_major = FW_VERSION_MAJOR;
    r->fw_minor = FW_VERSION_MINOR;
    r->fw_patch = FW_VERSION_PATCH;
    r->axis_count = h->axis_count;
    r->queue_capacity = MOTION_QUEUE;
    r->reserved = 0;
    r->capabilities = dispatch_capabilities(h);
    r->build_id = h->build_id;
    for (unsigned i = 0; i < 3; i++) {
        r->board_uid[i] = h->board_uid[i];
    }
    r->board_type = h->board_id;
}

/* Aux inputs in protocol bits (FCP_AUX_IN_*). An absent interlock reads as closed. */
static uint8_t aux_inputs(const struct fw_core *c)
{
    uint32_t d = inputs_debounced(c), raw = inputs_asserted(c);
    uint8_t v = 0;
    if (!(d & HAL_IN_INTERLOCK)) {
        v |= FCP_AUX_IN_INTERLOCK_CLOSED;
    }
    if (raw & HAL_IN_ESTOP) {
        v |= FCP_AUX_IN_ESTOP_PRESSED;
    }
    if (d & HAL_IN_AUX(0)) {
        v |= FCP_AUX_IN_AUX_IN2;
    }
    if (d & HAL_IN_AUX(1)) {
        v |= FCP_AUX_IN_AUX_IN3;
    }
    return v;
}

static void status(const struct fw_core *c, fcp_status_rsp_msg_t *r)
{
    r->state = c->sm.state;
    r->fault = c->sm.fault;
    r->homed_mask = c->sm.homed;
    r->moving_mask = c->st.running;
    r->limit_mask = (uint8_t)(inputs_asserted(c) & HAL_IN_LIMITS_ALL); /* switches closed at the last sample */
    r->inputs = aux_inputs(c);
    r->outputs = c->sm.aux_out;
    r->queue_depth = motion_queue_depth(c);
    r->watchdog_ms = c->sm.watchdog_ms;
    r->current_move_id = motion_current_id(c);
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        r->position_um[a] = motion_position_um(c, a);
    }
    r->time_us = c->hal->clock_us(c->hal->ctx);
}

static fcp_err_t configure_axis(struct fw_core *c, const fcp_configure_axis_msg_t *m, fcp_diag_t *diag)
{
    fcp_err_t e = config_check_axis(c->hal, m, diag);
    if (e != FCP_ERR_OK) {
        return e;
    }
    c->cfg.axis[m->axis] = *m;
    c->cfg.configured |= (uint8_t)(1u << m->axis);
    c->sm.homed &= (uint8_t)~(1u << m->axis);
    machine_settle_state(c);
    return FCP_ERR_OK;
}

void dispatch_safety(struct fw_core *c, uint8_t bits)
{
    if (bits & FW_SAFETY_ESTOP) {
        machine_estop(c, false);
    } else if ((bits & FW_SAFETY_STOP) && fcp_state_accepts((fcp_state_t)c->sm.state, FCP_MSG_STOP)) {
        machine_stop(c);
    }
}

void dispatch_status_payload(const struct fw_core *c, uint8_t *out)
{
    fcp_msg_t m;
    size_t len = 0;
    fcp_msg_init(&m, FCP_MSG_STATUS_RSP, 0);
    status(c, &m.u.status_rsp);
    if (fcp_msg_pack(&m, out, FW_STATUS_PAYLOAD, &len, NULL) != FCP_ERR_OK || len != FW_STATUS_PAYLOAD) {
        memset(out, 0, FW_STATUS_PAYLOAD); /* cannot happen: status() fills every field within its range */
    }
}

static fcp_err_t set_aux(struct fw_core *c, const fcp_set_aux_msg_t *m, fcp_diag_t *diag)
{
    uint8_t valid = (uint8_t)((1u << HAL_MAX_AUX_OUT) - 1u);
    uint8_t present = (uint8_t)((c->hal->outputs_present >> HAL_OUT_AUX0) & valid);
    if (m->mask & ~valid) {
        diag->field = 0;
        diag->detail = valid;
        return FCP_ERR_BAD_VALUE;
    }
    if (m->mask & ~present) {
        diag->field = 0;
        diag->detail = present;
        return FCP_ERR_NOT_SUPPORTED;
    }
    machine_set_aux(c, m->mask, m->value);
    return FCP_ERR_OK;
}

static fcp_err_t config_write(struct fw_core *c, const fcp_config_write_msg_t *m, fcp_config_value_msg_t *r,
                              fcp_diag_t *diag)
{
    int axis = -1;
    fcp_err_t e = config_set(&c->cfg, c->hal, m->key, m->value, &axis, diag);
    if (e != FCP_ERR_OK) {
        return e;
    }
    if (axis >= 0) {
        c->sm.homed &= (uint8_t)~(1u << axis);
        machine_settle_state(c);
    }
    if (m->key == FCP_CFG_LIMIT_ACTIVE_LOW) {
        inputs_update_polarity(c);
    }
    r->key = m->key;
    return config_get(&c->cfg, m->key, &r->value);
}

static fcp_err_t reboot(struct fw_core *c, uint8_t kind, int32_t *missing_cap)
{
    if (kind == MACHINE_REBOOT_BOOTLOADER && !(c->hal->flags & HAL_FLAG_DFU)) {
        *missing_cap = FCP_CAP_DFU_DETACH;
        return FCP_ERR_NOT_SUPPORTED;
    }
    c->sm.reboot = kind;
    c->sm.reboot_since_us = c->hal->clock_us(c->hal->ctx);
    return FCP_ERR_OK;
}

fcp_err_t dispatch_request(void *ctx, const fcp_msg_t *req, fcp_msg_t *rsp, fcp_diag_t *diag)
{
    struct fw_core *c = ctx;
    switch (req->id) {
    case FCP_MSG_IDENTIFY:
        identify(c, &rsp->u.identify_rsp);
        return FCP_ERR_OK;
    case FCP_MSG_GET_STATUS:
        status(c, &rsp->u.status_rsp);
        return FCP_ERR_OK;
    case FCP_MSG_CONFIGURE_AXIS:
        return configure_axis(c, &req->u.configure_axis, diag);
    case FCP_MSG_HOME:
        return machine_home(c, req->u.home.axis_mask, diag);
    case FCP_MSG_MOVE:
        return machine_move(c, &req->u.move, &rsp->u.move_queued, diag);
    case FCP_MSG_STOP:
        machine_stop(c);
        return FCP_ERR_OK;
    case FCP_MSG_ESTOP:
        machine_estop(c, false);
        return FCP_ERR_OK;
    case FCP_MSG_CLEAR_FAULT:
        return machine_clear_fault(c, &diag->detail);
    case FCP_MSG_TRIGGER: {
        fcp_err_t e = motion_trigger(c, &req->u.trigger);
        diag->detail = e == FCP_ERR_NOT_SUPPORTED ? (int32_t)FCP_CAP_CAMERA_TRIGGER : 0;
        return e;
    }
    case FCP_MSG_SET_AUX: {
        fcp_err_t e = set_aux(c, &req->u.set_aux, diag);
        rsp->u.aux_state.outputs = c->sm.aux_out;
        rsp->u.aux_state.inputs = aux_inputs(c);
        return e;
    }
    case FCP_MSG_GET_AUX:
        rsp->u.aux_state.outputs = c->sm.aux_out;
        rsp->u.aux_state.inputs = aux_inputs(c);
        return FCP_ERR_OK;
    case FCP_MSG_HEARTBEAT:
        c->sm.watchdog_ms = req->u.heartbeat.timeout_ms;
        return FCP_ERR_OK;
    case FCP_MSG_CONFIG_READ:
        rsp->u.config_value.key = req->u.config_read.key;
        diag->field = 0; /* UNKNOWN_KEY names the key (PROTOCOL.md 6.1) */
        diag->detail = req->u.config_read.key;
        return config_get(&c->cfg, req->u.config_read.key, &rsp->u.config_value.value);
    case FCP_MSG_CONFIG_WRITE:
        return config_write(c, &req->u.config_write, &rsp->u.config_value, diag);
    case FCP_MSG_CONFIG_SAVE:
        if (!(c->hal->flags & HAL_FLAG_PERSISTENT)) {
            diag->detail = FCP_CAP_PERSISTENT_CONFIG; /* nothing would survive a power cycle: refuse, do not pretend */
            return FCP_ERR_NOT_SUPPORTED;
        }
        return stepper_busy(&c->st) ? FCP_ERR_BUSY : store_save(&c->store, c->hal, &c->cfg);
    case FCP_MSG_CLOCK_QUERY:
        rsp->u.clock.time_us = c->hal->clock_us(c->hal->ctx);
        return FCP_ERR_OK;
    case FCP_MSG_REBOOT:
        return reboot(c, MACHINE_REBOOT_RESET, &diag->detail);
    case FCP_MSG_DETACH:
        return reboot(c, MACHINE_REBOOT_BOOTLOADER, &diag->detail);
    default:
        return FCP_ERR_UNKNOWN_ID; /* a request of the table this firmware does not implement */
    }
}
