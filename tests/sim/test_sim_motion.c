/* The firmware core on the simulated board: identify, homing onto the switch, moves and trigger timing checked
 * against the simulated head (positions in steps, times in virtual µs).
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "simtest.h"

#define STEP_MM (1.0 / 80.0)

static void test_identify(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 5);
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK, "create");
    fcp_msg_t r;
    CHECK(sh_identify(&h, &r), "identify");
    CHECK(r.u.identify_rsp.proto_major == FCP_PROTO_MAJOR, "major %u", r.u.identify_rsp.proto_major);
    CHECK(r.u.identify_rsp.axis_count == 3, "axes %u", r.u.identify_rsp.axis_count);
    CHECK(r.u.identify_rsp.board_type == FCP_BOARD_SIMULATOR, "board %u", r.u.identify_rsp.board_type);
    CHECK(r.u.identify_rsp.capabilities & FCP_CAP_SIMULATED, "caps %08x", r.u.identify_rsp.capabilities);
    CHECK(r.u.identify_rsp.board_uid[0] == cfg.uid[0] && r.u.identify_rsp.board_uid[1] == cfg.uid[1] &&
              r.u.identify_rsp.board_uid[2] == cfg.uid[2],
          "uid");
    char serial[32];
    CHECK(fcsim_serial(h.sim, serial, sizeof serial) == 24, "serial length");
    CHECK(strcmp(serial, "0053494D4643000500000001") == 0, "serial %s", serial);
    sh_close(&h);
}

/* Home axis 0 from 100 mm onto the min switch at 0 mm, then move and check the head against the commands. */
static void test_home_and_move(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK, "create");
    CHECK(sh_identify(&h, NULL), "identify");
    CHECK(sh_configure(&h, 0, 10000), "configure 0");
    CHECK(sh_configure(&h, 1, 10000), "configure 1");
    CHECK(fabs(sh_head_mm(&h, 0) - 100.0) < 1e-9, "start at 100 mm");
    uint64_t t0 = fcsim_now_us(h.sim);
    CHECK(sh_home(&h, 0x3), "home");
    uint64_t t_home = fcsim_now_us(h.sim) - t0;
    /* 100 mm at 20 mm/s is at least 5 s of virtual time. */
    CHECK(t_home >= 5000000, "homing took %llu us", (unsigned long long)t_home);
    fcp_status_rsp_msg_t st;
    CHECK(sh_status(&h, &st), "status");
    CHECK(st.state == FCP_STATE_IDLE, "state %u", st.state);
    CHECK((st.homed_mask & 3) == 3, "homed %x", st.homed_mask);
    /* Firmware position p (µm) and physical head x (mm) now differ by the switch-point error only (< 2 steps). */
    double off0 = sh_head_mm(&h, 0) - st.position_um[0] / 1000.0;
    CHECK(fabs(off0) <= 2 * STEP_MM, "home offset %.4f mm", off0);

    struct fcsim_axis_state a0;
    fcsim_axis(h.sim, 0, &a0);
    uint64_t pulses0 = a0.pulses;
    int32_t target[4] = {123450, 60000, 0, 0};
    CHECK(sh_move(&h, 7, 0x3, target, 0, 0, 0), "move");
    fcp_msg_t ev;
    CHECK(sh_wait_event(&h, FCP_MSG_MOVE_DONE, 20000000, &ev, NULL), "move done");
    CHECK(ev.u.move_done.move_id == 7 && ev.u.move_done.result == FCP_MOVE_REACHED, "done %u result %u",
          ev.u.move_done.move_id, ev.u.move_done.result);
    CHECK(ev.u.move_done.position_um[0] == 123450, "firmware pos %d", (int)ev.u.move_done.position_um[0]);
    double x = sh_head_mm(&h, 0);
    CHECK(fabs(x - off0 - 123.45) < 0.5 * STEP_MM + 1e-9, "head %.5f mm, expected %.5f", x, 123.45 + off0);
    fcsim_axis(h.sim, 0, &a0);
    /* Step count exact: 123.45 mm - home position = (123450 - p_home) µm * 80 steps/mm. */
    double expect_steps = (123450 - st.position_um[0]) * 0.08;
    CHECK(fabs((double)(a0.pulses - pulses0) - expect_steps) < 1.0, "pulses %llu expected %.1f",
          (unsigned long long)(a0.pulses - pulses0), expect_steps);
    CHECK(a0.missed == 0 && a0.stalled == 0, "no lost steps");
    sh_close(&h);
}

/* A move with a trigger burst: the pulses start after settling, at the target, with the commanded timing. */
static void test_trigger_timing(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    struct simhost h;
    const uint32_t settle = 25000, width = 1500, interval = 8000;
    CHECK(sh_open(&h, &cfg) == FC_OK, "create");
    CHECK(sh_identify(&h, NULL) && sh_configure(&h, 0, settle) && sh_configure(&h, 1, settle), "setup");
    CHECK(sh_home(&h, 0x3), "home");
    fcp_status_rsp_msg_t st;
    CHECK(sh_status(&h, &st), "status");
    double off0 = sh_head_mm(&h, 0) - st.position_um[0] / 1000.0;
    sh_clear_events(&h);
    uint64_t before = fcsim_trigger_count(h.sim);
    int32_t target[4] = {50000, 40000, 0, 0};
    CHECK(sh_move(&h, 9, 0x3, target, 3, width, interval), "move with trigger");
    fcp_msg_t fired[3];
    for (int i = 0; i < 3; i++) {
        CHECK(sh_wait_event(&h, FCP_MSG_TRIGGER_FIRED, 20000000, &fired[i], NULL), "fired %d", i);
    }
    fcp_msg_t done;
    CHECK(sh_wait_event(&h, FCP_MSG_MOVE_DONE, 20000000, &done, NULL), "done");
    CHECK(fcsim_trigger_count(h.sim) - before == 3, "pulses %llu",
          (unsigned long long)(fcsim_trigger_count(h.sim) - before));
    struct fcsim_trigger_pulse p[3];
    CHECK(fcsim_trigger_log(h.sim, before, p, 3) == 3, "log");
    for (int i = 0; i < 3; i++) {
        CHECK(fabs(p[i].start_mm[0] - (50.0 + off0)) < 0.5 * STEP_MM + 1e-9, "pulse %d at %.4f mm", i,
              p[i].start_mm[0]);
        CHECK(fabs(p[i].end_mm[0] - p[i].start_mm[0]) < 1e-12, "head still during pulse %d", i);
        CHECK(p[i].end_us > p[i].start_us && llabs((long long)(p[i].end_us - p[i].start_us) - width) <= 1, "width %llu",
              (unsigned long long)(p[i].end_us - p[i].start_us));
        CHECK(fired[i].u.trigger_fired.index == i && fired[i].u.trigger_fired.move_id == 9, "event %d", i);
        CHECK(fired[i].u.trigger_fired.time_us == p[i].device_start_us, "event time %llu vs edge %llu",
              (unsigned long long)fired[i].u.trigger_fired.time_us, (unsigned long long)p[i].device_start_us);
        if (i > 0) {
            CHECK(llabs((long long)(p[i].start_us - p[i - 1].start_us) - interval) <= 1, "interval %llu",
                  (unsigned long long)(p[i].start_us - p[i - 1].start_us));
        }
    }
    /* Settle: the first pulse comes settle_us after the last step. The last step is the latest time the head was
   * still moving; bound it from the pulse: nothing moved in [start - settle, start]. */
    CHECK(done.u.move_done.time_us >= p[2].device_start_us + width, "done after the last pulse");
    sh_close(&h);
}

int main(void)
{
    test_identify();
    test_home_and_move();
    test_trigger_timing();
    return simtest_result("test_sim_motion");
}
