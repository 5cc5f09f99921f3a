/* Every injectable fault has its effect on the firmware running on the simulated board: missed steps, stuck and
 * missing switches, frame loss and corruption, unplug / replug, reset, power loss, e-stop and interlock inputs.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <string.h>

#include "simtest.h"

/* A controller with axes 0 and 1 configured and homed. */
static void ready(struct simhost *h, uint32_t index)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, index);
    CHECK(sh_open(h, &cfg) == FC_OK, "create");
    CHECK(sh_identify(h, NULL) && sh_configure(h, 0, 5000) && sh_configure(h, 1, 5000), "configure");
    CHECK(sh_home(h, 0x3), "home");
    sh_clear_events(h);
}

static int32_t firmware_pos(struct simhost *h, unsigned a)
{
    fcp_status_rsp_msg_t s;
    return sh_status(h, &s) ? s.position_um[a] : INT32_MIN;
}

static void test_missed_steps(void)
{
    struct simhost h;
    ready(&h, 0);
    double start = sh_head_mm(&h, 0);
    int32_t p0 = firmware_pos(&h, 0);
    CHECK(fcsim_inject_spec(h.sim, "missed-steps=0:0.2", NULL, 0) == FC_OK, "inject");
    int32_t t[4] = {p0 + 100000, 0, 0, 0};
    CHECK(sh_move(&h, 1, 0x1, t, 0, 0, 0), "move");
    fcp_msg_t ev;
    CHECK(sh_wait_event(&h, FCP_MSG_MOVE_DONE, 10000000, &ev, NULL) && ev.u.move_done.result == FCP_MOVE_REACHED,
          "the firmware believes it arrived");
    struct fcsim_axis_state a;
    fcsim_axis(h.sim, 0, &a);
    double moved = sh_head_mm(&h, 0) - start;
    CHECK(moved > 70.0 && moved < 90.0, "head moved %.2f mm of 100 (20%% missed)", moved);
    CHECK(fabs(moved - (8000.0 - (double)a.missed) / 80.0) < 1e-9, "head = followed pulses (%llu missed)",
          (unsigned long long)a.missed);
    sh_close(&h);
}

static uint8_t wait_fault(struct simhost *h, uint64_t max_us)
{
    fcp_msg_t ev;
    return sh_wait_event(h, FCP_MSG_FAULT, max_us, &ev, NULL) ? ev.u.fault.fault : 0;
}

static void test_switch_faults(void)
{
    struct simhost h;
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 1);
    /* Missing home switch: the seek runs the whole span, the head stalls at the hard stop, homing fails. */
    CHECK(sh_open(&h, &cfg) == FC_OK && sh_identify(&h, NULL) && sh_configure(&h, 0, 0), "setup");
    CHECK(fcsim_inject_spec(h.sim, "missing=0:min", NULL, 0) == FC_OK, "inject missing");
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_HOME, 0);
    m.u.home.axis_mask = 1;
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_ACK, "home accepted");
    CHECK(wait_fault(&h, 60000000) == FCP_FAULT_HOMING_FAILED, "homing failed");
    struct fcsim_axis_state a;
    fcsim_axis(h.sim, 0, &a);
    CHECK(a.stalled > 0 && fabs(a.mm - cfg.axis[0].stop_min_mm) < 1e-9, "against the stop at %.3f mm, %llu stalled",
          a.mm, (unsigned long long)a.stalled);
    sh_close(&h);

    /* Stuck home switch: homing cannot move off it. */
    CHECK(sh_open(&h, &cfg) == FC_OK && sh_identify(&h, NULL) && sh_configure(&h, 0, 0), "setup");
    CHECK(fcsim_inject_spec(h.sim, "stuck=0:min", NULL, 0) == FC_OK, "inject stuck");
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_ACK, "home accepted");
    CHECK(wait_fault(&h, 60000000) == FCP_FAULT_HOMING_FAILED, "stuck switch fails homing");
    sh_close(&h);

    /* The far switch sticking closed during a move is a hard limit: motion stops, fault LIMIT. */
    ready(&h, 2);
    int32_t t[4] = {250000, 0, 0, 0};
    CHECK(sh_move(&h, 2, 0x1, t, 0, 0, 0), "long move");
    CHECK(fcsim_advance(h.sim, 300000) == FC_OK, "part of the way");
    double at = sh_head_mm(&h, 0);
    CHECK(fcsim_inject_spec(h.sim, "stuck=0:max", NULL, 0) == FC_OK, "inject stuck max");
    fcp_msg_t ev;
    CHECK(sh_wait_event(&h, FCP_MSG_LIMIT_HIT, 1000000, &ev, NULL) && ev.u.limit_hit.side == 1, "limit hit (max)");
    CHECK(wait_fault(&h, 1000000) == FCP_FAULT_LIMIT, "fault LIMIT");
    double stop = sh_head_mm(&h, 0);
    CHECK(fcsim_advance(h.sim, 1000000) == FC_OK && sh_head_mm(&h, 0) == stop, "no step after the stop");
    CHECK(stop - at < 5.0, "stopped within a few mm (%.3f)", stop - at);
    sh_close(&h);
}

static void test_link_faults(void)
{
    struct simhost h;
    ready(&h, 3);
    struct fcsim_info before, after;
    fcsim_info(h.sim, &before);
    CHECK(fcsim_inject_spec(h.sim, "drop-out=1", NULL, 0) == FC_OK, "drop everything host->device");
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_CONFIG_WRITE, 0);
    m.u.config_write.key = FCP_CFG_QUEUE_LOW_MARK;
    m.u.config_write.value = 7;
    CHECK(sh_call(&h, &m, NULL) == -1, "no answer to a lost request");
    fcsim_info(h.sim, &after);
    CHECK(after.dropped_out == before.dropped_out + 1, "counted: %llu", (unsigned long long)after.dropped_out);
    CHECK(fcsim_inject_spec(h.sim, "drop-out=0,drop-in=1", NULL, 0) == FC_OK, "now lose the answers");
    CHECK(sh_call(&h, &m, NULL) == -1, "answer lost");
    CHECK(fcsim_inject_spec(h.sim, "drop-in=0", NULL, 0) == FC_OK, "clean link");
    fcp_msg_t r;
    fcp_msg_init(&m, FCP_MSG_CONFIG_READ, 0);
    m.u.config_read.key = FCP_CFG_QUEUE_LOW_MARK;
    CHECK(sh_call(&h, &m, &r) == FCP_MSG_CONFIG_VALUE && r.u.config_value.value == 7,
          "the request whose answer was lost was executed (value %d)", (int)r.u.config_value.value);
    CHECK(fcsim_inject_spec(h.sim, "corrupt-in=1", NULL, 0) == FC_OK, "corrupt answers");
    uint32_t bad = h.bad_frames;
    fcsim_info(h.sim, &before);
    CHECK(sh_call(&h, &m, NULL) == -1, "no valid answer");
    if (fcp_stream_flush(&h.rx) != FCP_ERR_AGAIN) {
        h.bad_frames++; /* a cut-short candidate frame counts too */
    }
    fcsim_info(h.sim, &after);
    CHECK(after.corrupted_in > before.corrupted_in && h.bad_frames > bad,
          "corrupted answer (%llu) rejected by the host's decoder", (unsigned long long)after.corrupted_in);
    CHECK(fcsim_inject_spec(h.sim, "corrupt-in=0,corrupt-out=1", NULL, 0) == FC_OK, "corrupt requests");
    CHECK(sh_call(&h, &m, NULL) == -1, "corrupted request not answered as valid");
    CHECK(fcsim_inject_spec(h.sim, "corrupt-out=0", NULL, 0) == FC_OK, "clean");
    fcp_stream_init(&h.rx);
    CHECK(sh_call(&h, &m, &r) == FCP_MSG_CONFIG_VALUE, "works again");
    sh_close(&h);
}

static void test_unplug_replug(void)
{
    struct simhost h;
    ready(&h, 4);
    struct fcsim_info info;
    fcsim_info(h.sim, &info);
    uint32_t gen = info.usb_generation;
    uint64_t now = fcsim_now_us(h.sim);
    char spec[96];
    snprintf(spec, sizeof spec, "unplug@%lluus,replug@%lluus", (unsigned long long)(now + 200000),
             (unsigned long long)(now + 600000));
    CHECK(fcsim_inject_spec(h.sim, spec, NULL, 0) == FC_OK, "schedule %s", spec);
    int32_t t[4] = {200000, 0, 0, 0};
    CHECK(sh_move(&h, 3, 0x1, t, 0, 0, 0), "move");
    CHECK(fcsim_advance(h.sim, 250000) == FC_OK, "to 250 ms");
    fcsim_info(h.sim, &info);
    CHECK(!info.attached, "unplugged at its time");
    uint8_t buf[64];
    CHECK(fcsim_bulk_in(h.sim, buf, sizeof buf) == FC_ERR_NO_DEVICE &&
              fcsim_bulk_out(h.sim, buf, 3) == FC_ERR_NO_DEVICE,
          "no USB traffic while unplugged");
    double mid = sh_head_mm(&h, 0);
    CHECK(fcsim_advance(h.sim, 300000) == FC_OK, "to 550 ms");
    CHECK(sh_head_mm(&h, 0) > mid + 10.0, "the firmware keeps moving while unplugged");
    CHECK(fcsim_advance(h.sim, 100000) == FC_OK, "to 650 ms");
    fcsim_info(h.sim, &info);
    CHECK(info.attached && info.usb_generation == gen + 1, "replugged: enumerated again (generation %u)",
          info.usb_generation);
    fcp_stream_init(&h.rx);
    sh_clear_events(&h);
    fcp_status_rsp_msg_t st;
    CHECK(sh_status(&h, &st) && (st.state == FCP_STATE_MOVING || st.state == FCP_STATE_IDLE), "status after replug");
    fcp_msg_t ev;
    CHECK(sh_wait_event(&h, FCP_MSG_MOVE_DONE, 10000000, &ev, NULL) && ev.u.move_done.position_um[0] == 200000,
          "the move finished");
    /* An idle board, cable out and in with nothing in between: the first request after the replug is answered. */
    CHECK(fcsim_run_until_idle(h.sim, 1000000, NULL) == FC_OK, "idle");
    CHECK(fcsim_inject_spec(h.sim, "unplug,replug", NULL, 0) == FC_OK, "unplug + replug");
    fcp_stream_init(&h.rx);
    CHECK(sh_identify(&h, NULL), "answered right after the replug");
    sh_close(&h);
}

static void test_reset_and_power_loss(void)
{
    struct simhost h;
    ready(&h, 5);
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_SET_AUX, 0);
    m.u.set_aux.mask = 0x3;
    m.u.set_aux.value = 0x3;
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_AUX_STATE, "aux on");
    struct fcsim_io_state io;
    fcsim_io(h.sim, &io);
    CHECK(io.aux_on == 0x3, "aux outputs %x", io.aux_on);
    double x = sh_head_mm(&h, 0);
    struct fcsim_info info;
    fcsim_info(h.sim, &info);
    uint32_t boots = info.boots;
    CHECK(fcsim_inject_spec(h.sim, "reset", NULL, 0) == FC_OK, "reset");
    fcsim_io(h.sim, &io);
    CHECK(io.aux_on == 0 && io.enabled == 0, "outputs dropped at reset");
    sh_pump(&h, 10000);
    fcsim_info(h.sim, &info);
    CHECK(info.boots == boots + 1 && info.attached, "booted again (%u)", info.boots);
    fcp_stream_init(&h.rx);
    CHECK(sh_identify(&h, NULL), "identify");
    fcp_status_rsp_msg_t st;
    CHECK(sh_status(&h, &st) && st.state == FCP_STATE_UNHOMED && st.homed_mask == 0, "position lost: state %u homed %x",
          st.state, st.homed_mask);
    CHECK(sh_head_mm(&h, 0) == x, "the head did not move");
    int32_t t[4] = {10000, 0, 0, 0};
    fcp_msg_t r;
    fcp_msg_init(&m, FCP_MSG_MOVE, 0);
    m.u.move.axis_mask = 1;
    memcpy(m.u.move.target_um, t, sizeof t);
    CHECK(sh_call(&h, &m, &r) == FCP_MSG_ERROR && r.u.error.error == FCP_ERR_BAD_STATE, "moves refused until homed");

    /* Power loss in the middle of a move: stepping stops at once, RAM lost. */
    CHECK(sh_configure(&h, 0, 0) && sh_configure(&h, 1, 0) && sh_home(&h, 0x3), "home again");
    int32_t far[4] = {250000, 0, 0, 0};
    CHECK(sh_move(&h, 4, 0x1, far, 0, 0, 0), "move");
    CHECK(fcsim_advance(h.sim, 500000) == FC_OK, "moving");
    CHECK(fcsim_inject_spec(h.sim, "power-loss", NULL, 0) == FC_OK, "power loss");
    double cut_at = sh_head_mm(&h, 0);
    CHECK(fcsim_advance(h.sim, 2000000) == FC_OK && sh_head_mm(&h, 0) == cut_at, "no step after the power cut");
    fcsim_info(h.sim, &info);
    CHECK(info.boots == boots + 2 && info.attached, "back after the power cut");
    sh_close(&h);
}

static void test_inputs(void)
{
    struct simhost h;
    ready(&h, 6);
    CHECK(fcsim_set_input(h.sim, FCSIM_IN_ESTOP_PRESSED, true) == FC_OK, "press e-stop");
    CHECK(wait_fault(&h, 200000) == FCP_FAULT_ESTOP_INPUT, "e-stop input fault");
    fcp_status_rsp_msg_t st;
    CHECK(sh_status(&h, &st) && st.state == FCP_STATE_ESTOP, "state %u", st.state);
    CHECK(fcsim_set_input(h.sim, FCSIM_IN_ESTOP_PRESSED, false) == FC_OK, "release");
    CHECK(fcsim_set_input(h.sim, 99, true) == FC_ERR_RANGE, "bad input");
    sh_close(&h);

    ready(&h, 7);
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_CONFIG_WRITE, 0);
    m.u.config_write.key = FCP_CFG_INTERLOCK_REQUIRED;
    m.u.config_write.value = 1;
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_CONFIG_VALUE, "require the interlock");
    CHECK(fcsim_set_input(h.sim, FCSIM_IN_INTERLOCK_CLOSED, false) == FC_OK, "open it");
    CHECK(wait_fault(&h, 200000) == FCP_FAULT_INTERLOCK, "interlock fault");
    sh_close(&h);
}

int main(void)
{
    test_missed_steps();
    test_switch_faults();
    test_link_faults();
    test_unplug_replug();
    test_reset_and_power_loss();
    test_inputs();
    return simtest_result("test_sim_faults");
}
