/* SPDX-License-Identifier: MIT */
/* The gantry client against the simulated controller over one path (argv[1]: inproc | socket | usb): every
 * command and event, homing / moves / trigger timing against the simulated head, unplug and replug mid-move,
 * reset, watchdog expiry, and a lossy link with execution counting. */
#define _POSIX_C_SOURCE 200809L /* nanosleep */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "fcproto/fcproto.h"
#include "filtercam/safety.h"
#include "filtercam/transport_sim.h"
#include "simpath.h"

enum { AXES = 3, STEPS_PER_MM = 80 };

static simpath P;

/* Pop events until a device event `id` (0: any kind `kind`); 0 when found. */
static int wait_ev(fc_gantry *g, int kind, uint8_t id, int timeout_ms, fc_gantry_event *ev)
{
    fc_gantry_event tmp;
    ev = ev ? ev : &tmp;
    while (fc_gantry_next_event(g, ev, timeout_ms) == FC_OK) {
        if (ev->kind == kind && (kind != FC_EVENT_DEVICE || ev->msg.id == id)) {
            return 0;
        }
    }
    return -1;
}

static void drain(fc_gantry *g)
{
    fc_gantry_event ev;
    while (fc_gantry_next_event(g, &ev, 0) == FC_OK) {
    }
}

static double sim_mm(unsigned axis)
{
    struct fcsim_axis_state a;
    EXPECT_RC(sp_axis(&P, axis, &a), 0);
    return a.mm;
}

/* The client's view (status) and the simulated head agree on every axis. */
static void expect_positions_match(fc_gantry *g)
{
    fcp_status_rsp_msg_t st;
    EXPECT_RC(fc_gantry_get_status(g, &st), FC_OK);
    for (unsigned a = 0; a < AXES; a++) {
        EXPECT_NEAR(st.position_um[a] / 1000.0, sim_mm(a), 0.05);
    }
}

/* Drive the simulator (a status query lets the transport run it) until pulse `last` has ended. */
static struct fcsim_trigger_pulse pulse_done(fc_gantry *g, uint64_t last)
{
    struct fcsim_trigger_pulse p = {0};
    for (int i = 0; i < 1000; i++) {
        if (sp_trigger_log(&P, last, &p, 1) == 1 && p.end_us != 0) {
            return p;
        }
        EXPECT_RC(fc_gantry_get_status(g, NULL), FC_OK);
        EXPECT_RC(sp_advance(&P, 1000), 0);
    }
    EXPECT(p.end_us != 0);
    return p;
}

/* After a reset the device re-enumerates once its firmware has booted. With the fast clock virtual time moves
 * only when someone runs the simulator; over USB nobody does while the device is absent, so the test does. */
static void let_it_boot(void)
{
    struct fcsim_info info = {0};
    for (int i = 0; i < 200 && (sp_info(&P, &info) != 0 || !info.attached); i++) {
        EXPECT_RC(sp_advance(&P, 10000), 0);
    }
    EXPECT(info.attached);
}

static void configure(fc_gantry *g)
{
    for (uint8_t a = 0; a < AXES; a++) {
        fcp_configure_axis_msg_t c = {.axis = a,
                                      .flags = FCP_AXIS_FLAG_LIMITS_FITTED,
                                      .steps_per_mm_milli = STEPS_PER_MM * 1000,
                                      .travel_min_um = 1000,
                                      .travel_max_um = 299000,
                                      .max_velocity_um_s = 50000,
                                      .max_accel_um_s2 = 500000,
                                      .home_fast_um_s = 20000,
                                      .home_slow_um_s = 2000,
                                      .home_backoff_um = 2000,
                                      .home_position_um = 0,
                                      .backlash_um = 0,
                                      .settle_us = 1000};
        EXPECT_RC(fc_gantry_configure_axis(g, &c, NULL), FC_OK);
    }
}

static void home_all(fc_gantry *g)
{
    drain(g);
    fcp_ack_msg_t ack;
    EXPECT_RC(fc_gantry_home(g, (1u << AXES) - 1, &ack), FC_OK);
    for (unsigned a = 0; a < AXES; a++) {
        fc_gantry_event ev;
        EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_HOMED, 5000, &ev), 0);
        EXPECT_EQ(ev.msg.u.homed.axis, a);
        EXPECT_EQ(ev.msg.u.homed.result, 0);
    }
    uint8_t st;
    EXPECT_RC(fc_gantry_wait_state(g, FCP_SB_IDLE, 5000, &st), FC_OK);
    fcp_status_rsp_msg_t s;
    EXPECT_RC(fc_gantry_get_status(g, &s), FC_OK);
    EXPECT_EQ(s.homed_mask, (1u << AXES) - 1);
    for (unsigned a = 0; a < AXES; a++) {
        EXPECT_NEAR(sim_mm(a), 2.0, 0.05); /* switch at 0 mm, backed off 2 mm, coordinate 0 at the switch */
    }
    expect_positions_match(g);
}

static fcp_move_msg_t move_to(uint16_t id, double x, double y, double z)
{
    fcp_move_msg_t m = {
        .move_id = id, .axis_mask = 7, .target_um = {(int32_t)(x * 1000), (int32_t)(y * 1000), (int32_t)(z * 1000), 0}};
    return m;
}

static void test_moves_and_trigger(fc_gantry *g)
{
    fcp_move_msg_t m = move_to(1, 120.0, 40.0, 10.0);
    fcp_move_queued_msg_t q;
    EXPECT_RC(fc_gantry_move(g, &m, &q), FC_OK);
    EXPECT_EQ(q.move_id, 1);
    fcp_move_done_msg_t d;
    EXPECT_RC(fc_gantry_wait_move(g, 1, 10000, &d), FC_OK);
    EXPECT_EQ(d.result, FCP_MOVE_REACHED);
    EXPECT_NEAR(sim_mm(0), 120.0, 1.0 / STEPS_PER_MM);
    EXPECT_NEAR(sim_mm(1), 40.0, 1.0 / STEPS_PER_MM);
    EXPECT_NEAR(sim_mm(2), 10.0, 1.0 / STEPS_PER_MM);
    expect_positions_match(g);

    /* A move that fires the trigger after settling: the pulse happens at rest at the target. */
    uint64_t n0;
    EXPECT_RC(sp_trigger_count(&P, &n0), 0);
    drain(g);
    m = move_to(2, 60.0, 80.0, 20.0);
    m.flags = FCP_MOVE_FLAG_TRIGGER;
    m.trigger_width_us = 2000;
    m.trigger_count = 1;
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FC_OK);
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_TRIGGER_FIRED, 10000, &ev), 0);
    EXPECT_EQ(ev.msg.u.trigger_fired.move_id, 2);
    EXPECT_RC(fc_gantry_wait_move(g, 2, 10000, &d), FC_OK);
    struct fcsim_trigger_pulse pulse = pulse_done(g, n0);
    EXPECT_EQ(pulse.device_start_us, ev.msg.u.trigger_fired.time_us);
    EXPECT_NEAR(pulse.start_mm[0], 60.0, 1.0 / STEPS_PER_MM);
    EXPECT_NEAR(pulse.start_mm[1], 80.0, 1.0 / STEPS_PER_MM);
    EXPECT_NEAR(pulse.end_mm[0], 60.0, 1.0 / STEPS_PER_MM); /* head did not move during the exposure */

    /* TRIGGER request: a bracket of 3 pulses 20 ms apart, times identical to the simulator's edges. */
    drain(g);
    EXPECT_RC(sp_trigger_count(&P, &n0), 0);
    EXPECT_RC(fc_gantry_trigger(g, 5000, 3, 20000, NULL), FC_OK);
    uint64_t t[3] = {0};
    for (int i = 0; i < 3; i++) {
        EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_TRIGGER_FIRED, 5000, &ev), 0);
        EXPECT_EQ(ev.msg.u.trigger_fired.index, i);
        EXPECT_EQ(ev.msg.u.trigger_fired.move_id, FCP_MOVE_ID_NONE);
        t[i] = ev.msg.u.trigger_fired.time_us;
    }
    pulse_done(g, n0 + 2);
    struct fcsim_trigger_pulse log[3];
    EXPECT_EQ(sp_trigger_log(&P, n0, log, 3), 3);
    for (int i = 0; i < 3; i++) {
        EXPECT_EQ(log[i].device_start_us, t[i]);
        EXPECT_NEAR((double)(log[i].end_us - log[i].start_us), 5000.0, 50.0);
    }
    EXPECT_NEAR((double)(t[1] - t[0]), 20000.0, 50.0);
    EXPECT_NEAR((double)(t[2] - t[1]), 20000.0, 50.0);

    /* Queue several moves: MOVE_QUEUED depths, QUEUE_LOW, STATE_CHANGED back to IDLE. */
    drain(g);
    int32_t mark = 0;
    EXPECT_RC(fc_gantry_config_read(g, FCP_CFG_QUEUE_LOW_MARK, &mark), FC_OK);
    unsigned deepest = 0;
    for (uint16_t i = 0; i < 5; i++) {
        m = move_to((uint16_t)(10 + i), 30.0 + 40.0 * i, 30.0, 5.0);
        EXPECT_RC(fc_gantry_move(g, &m, &q), FC_OK);
        deepest = q.queue_depth > deepest ? q.queue_depth : deepest;
    }
    /* QUEUE_LOW is due once the queue drains to the mark from above. With the fast clock the device may finish
     * each move before the next arrives (over the umockdev bridge it does): then the queue never filled. */
    if (deepest > (unsigned)mark) {
        EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_QUEUE_LOW, 20000, NULL), 0);
    } else {
        fprintf(stderr, "[%s] queue never deeper than the low mark (%u): QUEUE_LOW not expected\n", simpath_name(&P),
                deepest);
    }
    EXPECT_RC(fc_gantry_wait_move(g, 14, 20000, &d), FC_OK);
    EXPECT_RC(fc_gantry_wait_state(g, FCP_SB_IDLE, 5000, NULL), FC_OK);
    EXPECT_NEAR(sim_mm(0), 190.0, 1.0 / STEPS_PER_MM);

    /* Out of travel is refused with the protocol code and nothing moves. */
    m = move_to(20, 2500.0, 0, 0);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FCP_ERR_BAD_VALUE); /* beyond the message's range: client-side */
    m = move_to(21, 299.5, 30.0, 5.0);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FCP_ERR_OUT_OF_TRAVEL);
    EXPECT_NEAR(sim_mm(0), 190.0, 1.0 / STEPS_PER_MM);
}

static void test_stop_estop_clear(fc_gantry *g)
{
    fcp_move_msg_t m = move_to(30, 290.0, 30.0, 5.0);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FC_OK);
    EXPECT_RC(fc_gantry_stop(g, NULL), FC_OK);
    fcp_move_done_msg_t d;
    EXPECT_RC(fc_gantry_wait_move(g, 30, 10000, &d), FC_OK);
    EXPECT(d.result == FCP_MOVE_STOPPED || d.result == FCP_MOVE_REACHED);
    EXPECT_RC(fc_gantry_wait_state(g, FCP_SB_IDLE, 5000, NULL), FC_OK);
    expect_positions_match(g); /* positions stay valid after STOP */

    drain(g);
    fcp_ack_msg_t ack;
    EXPECT_RC(fc_gantry_estop(g, &ack), FC_OK);
    EXPECT_EQ(ack.state, FCP_STATE_ESTOP);
    fcp_status_rsp_msg_t st;
    EXPECT_RC(fc_gantry_get_status(g, &st), FC_OK);
    EXPECT_EQ(st.homed_mask, 0);
    m = move_to(31, 100.0, 100.0, 10.0);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FCP_ERR_BAD_STATE);
    EXPECT_EQ(fc_gantry_last_error()->state, FCP_STATE_ESTOP);
    EXPECT_RC(fc_gantry_clear_fault(g, &ack), FC_OK);
    EXPECT_EQ(ack.state, FCP_STATE_UNHOMED);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FCP_ERR_BAD_STATE); /* refused until homed again */
    home_all(g);
}

/* A second client (the safety channel: no claim, PROTOCOL.md 1.2) reads the status of a long move another session
 * drives, then STOPs it (a controlled deceleration: positions stay valid) and, on the next move, ESTOPs it. The
 * deceleration distance itself is checked against the real-time simulator in tests/python/test_gantry_stop.py. */
static void test_second_client(fc_gantry *g)
{
    if (P.kind == PATH_USB) {
        /* The umockdev bridge serves each device node to one opener: a second libusb context on the node (the
         * safety channel) makes its ioctl socket fail and the preload library abort. Over USB the channel is
         * covered by the firmware's USB stack test (tests/firmware_port/test_usbd_control.c) and needs hardware
         * end to end. */
        fprintf(stderr, "[usb] second client skipped: the umockdev bridge serves one opener per device node\n");
        return;
    }
    char spec[128];
    snprintf(spec, sizeof spec, "socket:%s", P.sock);
    fc_safety *s = NULL;
    EXPECT_RC(P.kind == PATH_INPROC ? fc_safety_open_sim(P.sim, &s)
                                    : fc_safety_open(P.kind == PATH_USB ? "usb" : spec, NULL, &s),
              FC_OK);
    if (!s) {
        return;
    }
    fcp_move_msg_t far = move_to(39, 3000.0, 2.0, 2.0); /* beyond the protocol's range: refused, nothing sent */
    EXPECT_RC(fc_gantry_move(g, &far, NULL), FCP_ERR_BAD_VALUE);
    EXPECT(strstr(fc_gantry_last_error()->message, "MOVE.target_um must be -2000000") != NULL);
    for (uint16_t id = 40; id <= 41; id++) {
        drain(g);
        double from = sim_mm(0), to = 290.0;
        fcp_move_msg_t m = move_to(id, to, 2.0, 2.0);
        /* 0.5 mm/s: ten minutes of device time, so that even the fast virtual clock of an idle machine is still
         * moving when the poll below sees it (5 mm/s finished within one 5 ms poll interval in CI); in process,
         * where the fast clock runs the whole move as fast as the CPU allows, 0.05 mm/s (0.5 mm/s finished between
         * the poll and the STOP in 3 of 15 runs on a quiet machine) */
        m.max_velocity_um_s = P.kind == PATH_INPROC ? 50 : 500;
        EXPECT_RC(fc_gantry_move(g, &m, NULL), FC_OK);
        fcp_status_rsp_msg_t st = {0};
        for (int i = 0; i < 6000 && !(st.state == FCP_STATE_MOVING && fabs(st.position_um[0] / 1000.0 - from) > 5);
             i++) { /* at most 30 s of wall time: over USB the emulated device answers from a Python loop */
            EXPECT_RC(fc_safety_status(s, &st), FC_OK);
            nanosleep(&(struct timespec){0, 5000000}, NULL);
        }
        EXPECT_EQ(st.state, FCP_STATE_MOVING);
        EXPECT_RC(fc_safety_send(s, id == 40 ? FCP_MSG_STOP : FCP_MSG_ESTOP), FC_OK);
        fcp_move_done_msg_t d;
        EXPECT_RC(fc_gantry_wait_move(g, id, 10000, &d), FC_OK);
        EXPECT_EQ(d.result, id == 40 ? FCP_MOVE_STOPPED : FCP_MOVE_ABORTED);
        EXPECT(fabs(d.position_um[0] / 1000.0 - to) > 10.0); /* stopped on the way */
        fcp_status_rsp_msg_t after;
        EXPECT_RC(fc_safety_status(s, &after), FC_OK);
        EXPECT_EQ(after.state, id == 40 ? FCP_STATE_IDLE : FCP_STATE_ESTOP);
        EXPECT_EQ(after.position_um[0], d.position_um[0]);
        if (id == 40) {
            expect_positions_match(g);
        }
    }
    EXPECT_RC(fc_safety_send(s, FCP_MSG_MOVE), FC_ERR_INVALID_ARGUMENT);
    fc_safety_close(s);
    EXPECT_RC(fc_gantry_clear_fault(g, NULL), FC_OK);
    home_all(g);
}

static void test_aux_config_clock(fc_gantry *g)
{
    fcp_aux_state_msg_t aux;
    EXPECT_RC(fc_gantry_set_aux(g, FCP_AUX_OUT_LIGHT_POWER | FCP_AUX_OUT_FILTER_SLIDE, FCP_AUX_OUT_FILTER_SLIDE, &aux),
              FC_OK);
    EXPECT_EQ(aux.outputs & 3, FCP_AUX_OUT_FILTER_SLIDE);
    struct fcsim_io_state io;
    EXPECT_RC(sp_io(&P, &io), 0);
    EXPECT_EQ(io.aux_on & 3, 2);
    EXPECT_RC(fc_gantry_get_aux(g, &aux), FC_OK);
    EXPECT_EQ(aux.outputs & 3, FCP_AUX_OUT_FILTER_SLIDE);

    int32_t v = 0;
    EXPECT_RC(fc_gantry_config_write(g, FCP_CFG_QUEUE_LOW_MARK, 3, &v), FC_OK);
    EXPECT_EQ(v, 3);
    EXPECT_RC(fc_gantry_config_read(g, FCP_CFG_QUEUE_LOW_MARK, &v), FC_OK);
    EXPECT_EQ(v, 3);
    EXPECT_RC(fc_gantry_config_read(g, FCP_CFG_AXIS(0, 2), &v), FC_OK); /* steps_per_mm_milli */
    EXPECT_EQ(v, STEPS_PER_MM * 1000);
    EXPECT_RC(fc_gantry_config_read(g, 0x0999, &v), FCP_ERR_UNKNOWN_KEY);
    EXPECT_RC(fc_gantry_config_save(g, NULL), FC_OK);

    uint64_t d0 = 0, d1 = 0;
    EXPECT_RC(fc_gantry_clock_query(g, &d0), FC_OK);
    EXPECT_RC(fc_gantry_clock_query(g, &d1), FC_OK);
    EXPECT(d1 >= d0);
    fc_clock_estimate ce = fc_gantry_clock(g);
    EXPECT(ce.valid);
    EXPECT(ce.samples_used >= 1);
}

/* Unplugged while a move runs, plugged back once the client has reported it: the client reopens the device by
 * its serial number and the status shows the truth (the firmware kept running: still homed, move completed). */
static void test_unplug_mid_move(fc_gantry *g)
{
    struct fcsim_info info;
    EXPECT_RC(sp_info(&P, &info), 0);
    drain(g);
    fcp_move_msg_t m = move_to(40, 280.0, 200.0, 50.0); /* several seconds of virtual time */
    char spec[64];
    snprintf(spec, sizeof spec, "unplug@%lluus", (unsigned long long)(info.now_us + 1000000));
    EXPECT_RC(sp_inject(&P, spec), 0);
    double start = sim_mm(0);
    /* The device starts the move at once; its MOVE_QUEUED may be lost with the unplug (over the umockdev bridge
     * the fast clock can run past the unplug before the host has read it): then the call says so. */
    int rc = fc_gantry_move(g, &m, NULL);
    EXPECT(rc == FC_OK || rc == FC_ERR_DISCONNECTED);
    EXPECT_EQ(wait_ev(g, FC_EVENT_DISCONNECTED, 0, 10000, NULL), 0);
    EXPECT_RC(fc_gantry_get_status(g, NULL), FC_ERR_DISCONNECTED);
    double at_unplug = sim_mm(0);
    EXPECT(at_unplug > start + 1.0 && at_unplug < 279.0); /* unplugged mid-move */
    EXPECT_RC(sp_inject(&P, "replug"), 0);
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_RECONNECTED, 0, 10000, &ev), 0);
    EXPECT_EQ(ev.msg.id, FCP_MSG_STATUS_RSP);
    EXPECT_EQ(ev.msg.u.status_rsp.homed_mask, (1u << AXES) - 1); /* an unplug loses nothing on the device */
    EXPECT_RC(fc_gantry_wait_state(g, FCP_SB_IDLE, 10000, NULL), FC_OK);
    EXPECT_NEAR(sim_mm(0), 280.0, 1.0 / STEPS_PER_MM);
    expect_positions_match(g);
    fc_gantry_stats s;
    fc_gantry_get_stats(g, &s);
    EXPECT(s.disconnects >= 1 && s.reconnects >= 1);
}

/* An MCU reset: the client reconnects; positions are lost and moves are refused until homed. */
static void test_reset(fc_gantry *g)
{
    drain(g);
    EXPECT_RC(sp_inject(&P, "reset"), 0);
    let_it_boot();
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_RECONNECTED, 0, 10000, &ev), 0);
    EXPECT_EQ(ev.msg.u.status_rsp.homed_mask, 0);
    EXPECT_EQ(ev.msg.u.status_rsp.state, FCP_STATE_UNHOMED);
    fcp_move_msg_t m = move_to(50, 100.0, 100.0, 10.0);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FCP_ERR_BAD_STATE);
    int32_t v = 0;
    EXPECT_RC(fc_gantry_config_read(g, FCP_CFG_QUEUE_LOW_MARK, &v), FC_OK);
    EXPECT_EQ(v, 3); /* saved before the reset: loaded from flash at boot */
    home_all(g);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FC_OK);
    EXPECT_RC(fc_gantry_wait_move(g, 50, 10000, NULL), FC_OK);
}

/* Heartbeats stop: the device watchdog expires (virtual time advanced by the test). */
static void test_watchdog(fc_gantry *g)
{
    drain(g);
    EXPECT_RC(fc_gantry_set_heartbeat(g, 0, 300), FC_OK);
    EXPECT_RC(sp_advance(&P, 1000000), 0);
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_WATCHDOG_EXPIRED, 5000, &ev), 0);
    EXPECT_EQ(ev.msg.u.watchdog_expired.timeout_ms, 300);
    EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_FAULT, 5000, &ev), 0);
    EXPECT_EQ(ev.msg.u.fault.fault, FCP_FAULT_WATCHDOG);
    EXPECT_RC(fc_gantry_heartbeat(g, 0, NULL), FC_OK);
    EXPECT_RC(fc_gantry_clear_fault(g, NULL), FC_OK);
    home_all(g);
}

/* CLEAR_FAULT after the cause was removed on the simulator: the firmware sees it once the input has settled
 * (switch bounce, debouncing), which takes virtual time. */
static void clear_once_released(fc_gantry *g)
{
    int rc = FCP_ERR_CAUSE_PERSISTS;
    for (int i = 0; i < 50 && rc == FCP_ERR_CAUSE_PERSISTS; i++) {
        EXPECT_RC(sp_advance(&P, 10000), 0);
        rc = fc_gantry_clear_fault(g, NULL);
    }
    EXPECT_RC(rc, FC_OK);
}

/* A limit switch stuck closed during a move: LIMIT_HIT, FAULT LIMIT, the abort in MOVE_DONE; CLEAR_FAULT works
 * once the switch works again; then home again. */
static void test_limit(fc_gantry *g)
{
    drain(g);
    struct fcsim_info info;
    EXPECT_RC(sp_info(&P, &info), 0);
    char spec[64];
    snprintf(spec, sizeof spec, "stuck=0:max@%lluus", (unsigned long long)(info.now_us + 500000));
    EXPECT_RC(sp_inject(&P, spec), 0); /* the switch closes half a second into the move */
    fcp_move_msg_t m = move_to(60, 200.0, 100.0, 10.0);
    EXPECT_RC(fc_gantry_move(g, &m, NULL), FC_OK);
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_LIMIT_HIT, 10000, &ev), 0);
    EXPECT_EQ(ev.msg.u.limit_hit.axis, 0);
    EXPECT_EQ(ev.msg.u.limit_hit.side, 1);
    EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_FAULT, 5000, &ev), 0);
    EXPECT_EQ(ev.msg.u.fault.fault, FCP_FAULT_LIMIT);
    fcp_move_done_msg_t d;
    EXPECT_RC(fc_gantry_wait_move(g, 60, 5000, &d), FC_OK);
    EXPECT_EQ(d.result, FCP_MOVE_ABORTED);
    EXPECT_RC(sp_inject(&P, "working=0:max"), 0);
    clear_once_released(g);
    home_all(g);
}

/* The e-stop button: FAULT event ESTOP_INPUT, CLEAR_FAULT refused while it is pressed, accepted once released. */
static void test_estop_input(fc_gantry *g)
{
    drain(g);
    EXPECT_RC(sp_set_input(&P, FCSIM_IN_ESTOP_PRESSED, true), 0);
    EXPECT_RC(sp_advance(&P, 10000), 0);
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_DEVICE, FCP_MSG_FAULT, 5000, &ev), 0);
    EXPECT_EQ(ev.msg.u.fault.fault, FCP_FAULT_ESTOP_INPUT);
    EXPECT_RC(fc_gantry_clear_fault(g, NULL), FCP_ERR_CAUSE_PERSISTS);
    EXPECT_RC(sp_set_input(&P, FCSIM_IN_ESTOP_PRESSED, false), 0);
    clear_once_released(g);
    home_all(g);
}

typedef struct lossy_worker {
    fc_gantry *g;
    int ok, timeouts, busy, other;
    pthread_t th;
} lossy_worker;

static void *lossy_main(void *arg)
{
    lossy_worker *w = arg;
    for (int i = 0; i < 500; i++) {
        int rc, tries = 0;
        while ((rc = fc_gantry_trigger(w->g, 10, 1, 0, NULL)) == FCP_ERR_BUSY && tries++ < 50) {
            fc_gantry_get_status(w->g, NULL); /* lets the other thread's pulse end */
        }
        w->ok += rc == FC_OK;
        w->timeouts += rc == FC_ERR_TIMEOUT;
        w->busy += tries + (rc == FCP_ERR_BUSY); /* another thread's pulse still high: refused, not executed */
        w->other += rc != FC_OK && rc != FC_ERR_TIMEOUT && rc != FCP_ERR_BUSY;
        rc = fc_gantry_get_status(w->g, NULL);
        w->timeouts += rc == FC_ERR_TIMEOUT;
        w->other += rc != FC_OK && rc != FC_ERR_TIMEOUT;
    }
    return NULL;
}

/* 5 % of transfers dropped and 1 % corrupted both ways, thousands of commands from 4 threads: none is lost and
 * every one is executed exactly once (trigger pulses counted by the simulator). */
static void test_lossy(fc_gantry *g)
{
    uint64_t n0, n1;
    EXPECT_RC(sp_trigger_count(&P, &n0), 0);
    EXPECT_RC(sp_inject(&P, "seed=7,drop=0.05,corrupt=0.01"), 0);
    lossy_worker w[4];
    for (int i = 0; i < 4; i++) {
        w[i] = (lossy_worker){.g = g};
        EXPECT_EQ(pthread_create(&w[i].th, NULL, lossy_main, &w[i]), 0);
    }
    int ok = 0, timeouts = 0, busy = 0, other = 0;
    for (int i = 0; i < 4; i++) {
        pthread_join(w[i].th, NULL);
        ok += w[i].ok;
        timeouts += w[i].timeouts;
        busy += w[i].busy;
        other += w[i].other;
    }
    EXPECT_RC(sp_inject(&P, "drop=0,corrupt=0"), 0);
    for (int i = 0; i < 10; i++) { /* an ACKed TRIGGER has started: let its pulse reach the output */
        EXPECT_RC(fc_gantry_get_status(g, NULL), FC_OK);
        EXPECT_RC(sp_advance(&P, 1000), 0);
    }
    EXPECT_RC(sp_trigger_count(&P, &n1), 0);
    struct fcsim_info info;
    EXPECT_RC(sp_info(&P, &info), 0);
    fc_gantry_stats st;
    fc_gantry_get_stats(g, &st);
    fprintf(stderr,
            "[%s] lossy: %d triggers ok, %d busy, %d timeouts, %d other; %llu pulses; %llu retransmissions; "
            "dropped %llu/%llu corrupted %llu/%llu (out/in)\n",
            simpath_name(&P), ok, busy, timeouts, other, (unsigned long long)(n1 - n0),
            (unsigned long long)st.retransmissions, (unsigned long long)info.dropped_out,
            (unsigned long long)info.dropped_in, (unsigned long long)info.corrupted_out,
            (unsigned long long)info.corrupted_in);
    EXPECT_EQ(other, 0);
    EXPECT(ok > 1900);
    EXPECT_EQ(timeouts, 0);          /* 9 attempts each: ~3e-9 per command at this loss rate (PROTOCOL.md §3) */
    EXPECT(n1 - n0 >= (uint64_t)ok); /* no success without its execution */
    EXPECT(n1 - n0 <= (uint64_t)ok + (uint64_t)timeouts); /* nothing executed twice */
    EXPECT(info.dropped_out > 0 && info.dropped_in > 0 && info.corrupted_out > 0 && info.corrupted_in > 0);
}

/* REBOOT: answered, then a reconnect with positions lost. DETACH last: the device leaves for its bootloader. */
static void test_reboot_detach(fc_gantry *g)
{
    drain(g);
    EXPECT_RC(fc_gantry_reboot(g, NULL), FC_OK);
    EXPECT_EQ(wait_ev(g, FC_EVENT_DISCONNECTED, 0, 10000, NULL), 0);
    let_it_boot();
    fc_gantry_event ev;
    EXPECT_EQ(wait_ev(g, FC_EVENT_RECONNECTED, 0, 10000, &ev), 0);
    EXPECT_EQ(ev.msg.u.status_rsp.homed_mask, 0);
    fcp_identify_rsp_msg_t id;
    EXPECT_RC(fc_gantry_identity(g, &id), FC_OK);
    if (id.capabilities & FCP_CAP_DFU_DETACH) {
        EXPECT_RC(fc_gantry_detach(g, NULL), FC_OK);
        EXPECT_EQ(wait_ev(g, FC_EVENT_DISCONNECTED, 0, 5000, NULL), 0);
        struct fcsim_info info;
        EXPECT_RC(sp_info(&P, &info), 0);
        EXPECT(info.bootloader);
    } else {
        EXPECT_RC(fc_gantry_detach(g, NULL), FC_ERR_UNSUPPORTED);
    }
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "inproc";
    simpath_kind kind = strcmp(path, "socket") == 0 ? PATH_SOCKET : strcmp(path, "usb") == 0 ? PATH_USB : PATH_INPROC;
    if (simpath_start(&P, kind, argc > 2 ? argv[2] : NULL) != 0) {
        if (kind == PATH_USB) {
            SKIP("not running under sim/umockdev/run.py (FILTERCAM_SIM_SOCKET unset)");
        }
        fprintf(stderr, "cannot start the simulator for path %s\n", path);
        return 1;
    }
    fc_gantry *g = NULL;
    int rc = simpath_open(&P, 50, &g);
    EXPECT_RC(rc, FC_OK);
    if (rc == FC_OK) {
        fcp_identify_rsp_msg_t id;
        EXPECT_RC(fc_gantry_identity(g, &id), FC_OK);
        EXPECT_EQ(id.proto_major, FCP_PROTO_MAJOR);
        EXPECT(id.capabilities & FCP_CAP_SIMULATED);
        EXPECT_EQ(id.axis_count, AXES);
        configure(g);
        home_all(g);
        const char *only = getenv("FCTEST_ONLY"); /* debugging: run one scenario after homing */
        if (only && strcmp(only, "reset") == 0) {
            test_reset(g);
        } else if (only && strcmp(only, "unplug") == 0) {
            test_unplug_mid_move(g);
        } else if (only && strcmp(only, "second") == 0) {
            test_second_client(g);
        } else if (only && strcmp(only, "estop") == 0) {
            test_estop_input(g);
        } else if (only && strcmp(only, "lossy") == 0) {
            test_lossy(g);
        } else if (only && strcmp(only, "limit+estop") == 0) {
            test_limit(g);
            test_estop_input(g);
        } else if (!only) {
            test_moves_and_trigger(g);
            test_stop_estop_clear(g);
            test_second_client(g);
            test_aux_config_clock(g);
            test_limit(g);
            test_estop_input(g);
            test_unplug_mid_move(g);
            test_reset(g);
            test_watchdog(g);
            test_lossy(g);
            test_reboot_detach(g);
        }
        fc_gantry_close(g);
    }
    simpath_stop(&P);
    TEST_DONE();
}
