/* Units of the simulated hardware, without the firmware: virtual clock, motor, limit switches, link faults, flash
 * file, USB packets, fault-plan syntax.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "byte_fifo.h"
#include "flash_file.h"
#include "limit_switch.h"
#include "link_faults.h"
#include "motor.h"
#include "sim_dcd.h"
#include "simtest.h"
#include "vclock.h"

static void test_vclock(void)
{
    struct vclock c;
    vclock_init(&c, false);
    enum vclock_timer t;
    uint64_t at;
    CHECK(!vclock_next(&c, &t, &at), "empty");
    vclock_arm(&c, VCLOCK_LOOP, 500);
    vclock_arm(&c, VCLOCK_STEP, 300);
    vclock_arm(&c, VCLOCK_CPU, 300);
    CHECK(vclock_next(&c, &t, &at) && t == VCLOCK_STEP && at == 300, "earliest, ties by slot: %d %llu", t,
          (unsigned long long)at);
    vclock_disarm(&c, VCLOCK_STEP);
    CHECK(vclock_next(&c, &t, &at) && t == VCLOCK_CPU, "next %d", t);
    vclock_set(&c, 1000);
    vclock_set(&c, 10);
    CHECK(c.now_ns == 1000, "never backwards");
    struct vclock r;
    vclock_init(&r, true);
    uint64_t a = vclock_wall_target(&r);
    struct timespec ts = {0, 2000000};
    nanosleep(&ts, NULL);
    uint64_t b = vclock_wall_target(&r);
    CHECK(b >= a + 2000000, "real time follows CLOCK_MONOTONIC: %llu -> %llu", (unsigned long long)a,
          (unsigned long long)b);
}

static struct fcsim_axis_cfg axis_cfg(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    return cfg.axis[0];
}

static void test_motor(void)
{
    struct fcsim_axis_cfg ac = axis_cfg();
    ac.start_mm = 0.5;
    ac.stop_min_mm = 0.0;
    struct motor m;
    struct sim_prng p;
    sim_prng_seed(&p, 3);
    motor_init(&m, &ac);
    CHECK(m.steps == 40, "start 0.5 mm = 40 steps, got %lld", (long long)m.steps);
    CHECK(!motor_pulse(&m, &p) && m.steps == 40, "disabled driver ignores pulses");
    m.enabled = true;
    m.dir = false;
    for (int i = 0; i < 50; i++) {
        motor_pulse(&m, &p);
    }
    CHECK(m.steps == 0 && m.stalled == 10, "hard stop eats steps: at %lld, stalled %llu", (long long)m.steps,
          (unsigned long long)m.stalled);
    m.dir = true;
    CHECK(motor_step_pin(&m, true, &p) && !motor_step_pin(&m, true, &p) && m.steps == 1, "rising edges only");
    m.missed_fraction = 0.25;
    for (int i = 0; i < 4000; i++) {
        motor_pulse(&m, &p);
    }
    CHECK(m.missed > 850 && m.missed < 1150, "missed %llu of 4000 at 25%%", (unsigned long long)m.missed);
    CHECK(m.steps == 1 + 4000 - (int64_t)m.missed, "position counts only followed pulses");
    CHECK(fabs(motor_mm(&m) - (double)m.steps / 80.0) < 1e-12, "mm");
}

static void test_switches(void)
{
    struct fcsim_switch_cfg no = {true, FCSIM_SWITCH_NO, 0.0, 200};
    struct limit_switch s;
    limit_switch_init(&s, &no, FCSIM_END_MIN, 80.0, 100, 7);
    CHECK(!s.pressed && !limit_switch_level(&s, 0), "open away from it");
    CHECK(!limit_switch_update(&s, 1, 1000), "not yet");
    CHECK(limit_switch_update(&s, 0, 5000000) && s.pressed, "pressed at its position");
    int changes = 0;
    bool last = limit_switch_level(&s, 5000000);
    for (uint64_t t = 5000000; t < 5000000 + 200000; t += 1000) {
        bool l = limit_switch_level(&s, t);
        changes += l != last;
        last = l;
    }
    CHECK(changes >= 2, "contact bounce inside the window (%d changes)", changes);
    CHECK(limit_switch_level(&s, 5000000 + 200000) && limit_switch_level(&s, 9000000), "settled pressed: NO reads 1");
    struct fcsim_switch_cfg nc = {true, FCSIM_SWITCH_NC, 300.0, 0};
    struct limit_switch m;
    limit_switch_init(&m, &nc, FCSIM_END_MAX, 80.0, 0, 1);
    CHECK(limit_switch_level(&m, 0), "NC reads 1 when not pressed");
    limit_switch_update(&m, 24000, 10);
    CHECK(m.pressed && !limit_switch_level(&m, 10), "NC reads 0 pressed (no bounce configured)");
    limit_switch_set_fault(&m, FCSIM_SWITCH_MISSING, 24000, 20);
    CHECK(!m.pressed, "missing switch never presses");
    limit_switch_set_fault(&m, FCSIM_SWITCH_STUCK, 0, 30);
    CHECK(m.pressed, "stuck switch presses anywhere");
    struct fcsim_switch_cfg none = {false, FCSIM_SWITCH_NC, 0.0, 0};
    limit_switch_init(&m, &none, FCSIM_END_MIN, 80.0, -100, 1);
    CHECK(!m.pressed && !limit_switch_level(&m, 0), "absent switch reads low");
}

struct sink {
    uint8_t buf[4096];
    size_t n, calls;
};

static void to_sink(void *arg, const uint8_t *d, size_t n)
{
    struct sink *s = arg;
    memcpy(s->buf + s->n, d, n);
    s->n += n;
    s->calls++;
}

/* Three valid frames (fcproto encoder) with a garbage byte between the first two. */
static size_t three_frames(uint8_t *out)
{
    size_t total = 0;
    for (int i = 0; i < 3; i++) {
        fcp_msg_t m;
        size_t n;
        fcp_diag_t d;
        fcp_msg_init(&m, FCP_MSG_HEARTBEAT, (uint16_t)(10 + i));
        m.u.heartbeat.timeout_ms = 500;
        fcp_msg_encode(&m, out + total, FCP_MAX_FRAME, &n, &d);
        total += n;
        if (i == 0) {
            out[total++] = 0x33;
        }
    }
    return total;
}

static void test_link_faults(void)
{
    uint8_t data[1024];
    size_t n = three_frames(data);
    struct sim_prng p;
    sim_prng_seed(&p, 9);
    struct link_faults d = {0};
    struct sink s = {0};
    link_faults_feed(&d, &p, data, n, to_sink, &s);
    CHECK(s.n == n && memcmp(s.buf, data, n) == 0 && s.calls == 1, "no fault: unchanged, at once");
    d.p_drop = 1.0;
    s = (struct sink){0};
    for (size_t i = 0; i < n; i++) {
        link_faults_feed(&d, &p, data + i, 1, to_sink, &s); /* byte by byte */
    }
    CHECK(s.n == 1 && s.buf[0] == 0x33 && d.frames == 3 && d.dropped == 3, "every frame dropped, garbage kept");
    d = (struct link_faults){.p_corrupt = 1.0};
    s = (struct sink){0};
    link_faults_feed(&d, &p, data, n, to_sink, &s);
    int bits = 0;
    for (size_t i = 0; i < n; i++) {
        bits += __builtin_popcount((unsigned)(s.buf[i] ^ data[i]));
    }
    CHECK(s.n == n && bits == 3 && d.corrupted == 3, "one bit flipped per frame: %d bits", bits);
    fcp_stream_t st;
    fcp_stream_init(&st);
    int ok = 0;
    for (size_t off = 0; off < s.n;) {
        size_t used;
        fcp_frame_t f;
        if (fcp_stream_feed(&st, s.buf + off, s.n - off, &used, &f) == FCP_ERR_OK) {
            ok++;
        }
        off += used;
    }
    CHECK(ok == 0, "no corrupted frame passes the CRC (%d did)", ok);
    d = (struct link_faults){.p_drop = 0.5};
    sim_prng_seed(&p, 1);
    for (int i = 0; i < 1000; i++) {
        s.n = 0;
        link_faults_feed(&d, &p, data, n, to_sink, &s);
    }
    CHECK(d.frames == 3000 && d.dropped > 1350 && d.dropped < 1650, "half dropped: %llu",
          (unsigned long long)d.dropped);
}

static void test_flash(void)
{
    char dir[] = "/tmp/fcsim-flash-XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "tmpdir");
    char path[64];
    snprintf(path, sizeof path, "%s/flash.bin", dir);
    struct flash_file f;
    CHECK(flash_file_open(&f, path, 2, 1024) == FLASH_FILE_OK, "open new");
    uint8_t b[8];
    CHECK(flash_file_read(&f, 1, 1016, b, 8) == FLASH_FILE_OK && b[0] == 0xFF && b[7] == 0xFF, "starts erased");
    const uint8_t a[4] = {0x0F, 0xF0, 0x55, 0x00};
    CHECK(flash_file_program(&f, 0, 8, a, 4) == FLASH_FILE_OK, "program");
    const uint8_t c[4] = {0xFF, 0x0F, 0xFF, 0xFF};
    CHECK(flash_file_program(&f, 0, 8, c, 4) == FLASH_FILE_OK, "program again");
    flash_file_read(&f, 0, 8, b, 4);
    CHECK(b[0] == 0x0F && b[1] == 0x00 && b[2] == 0x55 && b[3] == 0x00, "NOR: bits only cleared");
    CHECK(flash_file_program(&f, 0, 1022, a, 4) == FLASH_FILE_ERANGE && flash_file_erase(&f, 2) == FLASH_FILE_ERANGE,
          "range checks");
    CHECK(flash_file_persist(&f) == FLASH_FILE_OK && !f.dirty, "persist");
    struct stat st;
    CHECK(stat(path, &st) == 0 && st.st_size == 2048, "file is the whole flash");
    f.cut_after_bytes = 6;
    const uint8_t w[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    CHECK(flash_file_program(&f, 1, 0, w, 4) == FLASH_FILE_OK, "first 4 of 6");
    CHECK(flash_file_program(&f, 1, 4, w + 4, 4) == FLASH_FILE_CUT, "cut inside the second write");
    flash_file_read(&f, 1, 0, b, 8);
    CHECK(b[4] == 5 && b[5] == 6 && b[6] == 0xFF && b[7] == 0xFF, "bytes after the cut stay erased");
    CHECK(flash_file_close(&f) == FLASH_FILE_OK, "close persists");
    CHECK(flash_file_open(&f, path, 2, 1024) == FLASH_FILE_OK, "reopen");
    flash_file_read(&f, 1, 0, b, 8);
    CHECK(b[5] == 6 && b[6] == 0xFF, "survives reopen");
    f.cut_at_erase = 1;
    CHECK(flash_file_erase(&f, 1) == FLASH_FILE_CUT, "erase cut");
    flash_file_read(&f, 1, 0, b, 1);
    CHECK(b[0] == 0xFF, "first half erased");
    flash_file_read(&f, 0, 8, b, 1);
    CHECK(b[0] == 0x0F, "other slot untouched");
    flash_file_close(&f);
    CHECK(flash_file_open(&f, path, 2, 2048) == FLASH_FILE_ERANGE, "wrong size refused");
    unlink(path);
    CHECK(rmdir(dir) == 0, "no temp files left behind");
}

/* The firmware's USB stack on the simulator's host controller: bulk IN packet semantics, halt, detach. */
static void test_usb_packets(void)
{
    struct usbd u;
    struct sim_dcd host;
    uint32_t uid[3] = {0x00360025, 0x12345678, 0x9ABCDEF0};
    const struct usbd_app app = {NULL, NULL, NULL, NULL, NULL, NULL};
    usbd_init(&u, uid, &app, &sim_dcd_ops, &host);
    sim_dcd_init(&host, &u);
    uint8_t buf[256];
    CHECK(sim_dcd_bulk_in(&host, buf, sizeof buf) == FC_ERR_NO_DEVICE, "detached");
    sim_dcd_attach(&host);
    CHECK(u.configuration == 1, "enumerated and configured");
    CHECK(sim_dcd_bulk_in(&host, buf, sizeof buf) == FC_ERR_AGAIN, "empty");
    uint8_t data[200];
    for (int i = 0; i < 200; i++) {
        data[i] = (uint8_t)i;
    }
    CHECK(usbd_vendor_write(&u, data, 128) == 128, "queued");
    CHECK(sim_dcd_bulk_in(&host, buf, 64) == 64, "buffer full ends the transfer");
    CHECK(sim_dcd_bulk_in(&host, buf, 256) == 64 && buf[0] == 64, "last full packet: its ZLP ends the transfer");
    CHECK(sim_dcd_bulk_in(&host, buf, 256) == FC_ERR_AGAIN, "ZLP consumed with it");
    CHECK(usbd_vendor_drained(&u), "drained");
    usbd_vendor_write(&u, data, 64);
    CHECK(sim_dcd_bulk_in(&host, buf, 64) == 64, "exactly one packet into a 64-byte buffer");
    CHECK(sim_dcd_bulk_in(&host, buf, 64) == 0, "then the zero-length packet");
    usbd_vendor_write(&u, data, 100);
    CHECK(sim_dcd_bulk_in(&host, buf, 10) == FC_ERR_CAPACITY, "packet larger than the buffer");
    CHECK(sim_dcd_bulk_in(&host, buf, 256) == 100, "64 + short 36 in one transfer");
    struct fcsim_setup halt = {0x02, 3, 0, FCP_USB_EP_IN, 0};
    CHECK(sim_dcd_control(&host, &halt, NULL) == 0, "SET_FEATURE(HALT)");
    usbd_vendor_write(&u, data, 3);
    CHECK(sim_dcd_bulk_in(&host, buf, 64) == FC_ERR_STALL, "halted endpoint stalls");
    halt.bRequest = 1;
    CHECK(sim_dcd_control(&host, &halt, NULL) == 0 && sim_dcd_bulk_in(&host, buf, 64) == 3, "CLEAR_FEATURE(HALT)");
    struct fcsim_setup bad = {0x80, 0x06, 0x0700, 0, 10};
    CHECK(sim_dcd_control(&host, &bad, buf) == FC_ERR_STALL, "unknown descriptor stalls");
    usbd_vendor_write(&u, data, 3);
    sim_dcd_detach(&host);
    CHECK(usbd_vendor_drained(&u) && u.configuration == 0 && sim_dcd_control(&host, &bad, buf) == FC_ERR_NO_DEVICE,
          "detach loses buffers");
}

static void test_fault_spec(void)
{
    struct fcsim_fault f[16];
    size_t n;
    char err[128];
    CHECK(fcsim_parse_faults("seed=7,drop=0.05,corrupt-in=0.01,missed-steps=1:0.1,stuck=0:min,missing=2:max,"
                             "unplug@2s,replug@2500ms,reset@100,power-loss,power-loss-flash=37,power-loss-erase=1",
                             f, 16, &n, err, sizeof err) == FC_OK,
          "valid plan: %s", err);
    CHECK(n == 12, "items %zu", n);
    CHECK(f[0].kind == FCSIM_FAULT_SEED && f[0].value == 7, "seed");
    CHECK(f[1].kind == FCSIM_FAULT_LINK_DROP && f[1].dir == FCSIM_DIR_BOTH && f[1].probability == 0.05, "drop");
    CHECK(f[2].kind == FCSIM_FAULT_LINK_CORRUPT && f[2].dir == FCSIM_DIR_IN, "corrupt-in");
    CHECK(f[3].kind == FCSIM_FAULT_MISSED_STEPS && f[3].axis == 1 && f[3].probability == 0.1, "missed");
    CHECK(f[4].kind == FCSIM_FAULT_SWITCH && f[4].sw == FCSIM_SWITCH_STUCK && f[4].end == FCSIM_END_MIN, "stuck");
    CHECK(f[5].sw == FCSIM_SWITCH_MISSING && f[5].axis == 2 && f[5].end == FCSIM_END_MAX, "missing");
    CHECK(f[6].kind == FCSIM_FAULT_UNPLUG && f[6].at_us == 2000000 && f[7].at_us == 2500000, "times");
    CHECK(f[8].at_us == 100 && f[9].at_us == FCSIM_NOW, "µs default, now");
    CHECK(f[10].kind == FCSIM_FAULT_POWER_LOSS_FLASH && f[10].value == 37, "flash cut");
    const char *bad[] = {"drop=1.5",       "drop",           "unplug=3",   "stuck=4:min",
                         "stuck=0:middle", "missed-steps=0", "reset@soon", "frobnicate=1",
                         "seed=-1",        "drop=0.1,",      ",drop=0.1",  "power-loss-erase=0"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = '\0';
        CHECK(fcsim_parse_faults(bad[i], f, 16, &n, err, sizeof err) == FC_ERR_INVALID_ARGUMENT && err[0],
              "'%s' refused", bad[i]);
    }
    CHECK(fcsim_parse_faults("drop=0.1,drop=0.2,drop=0.3", f, 2, &n, err, sizeof err) == FC_ERR_INVALID_ARGUMENT,
          "capacity");
    uint32_t uid[3];
    CHECK(fcsim_uid_from_serial("1F", uid) == FC_OK && uid[0] == 0 && uid[1] == 0 && uid[2] == 0x1F, "short serial");
    CHECK(fcsim_uid_from_serial("0053494D4643000000000001", uid) == FC_OK && uid[0] == 0x0053494D, "full serial");
    CHECK(fcsim_uid_from_serial("XYZ", uid) == FC_ERR_INVALID_ARGUMENT &&
              fcsim_uid_from_serial("", uid) == FC_ERR_INVALID_ARGUMENT &&
              fcsim_uid_from_serial("0123456789ABCDEF012345678", uid) == FC_ERR_INVALID_ARGUMENT,
          "bad serials");
}

int main(void)
{
    test_vclock();
    test_motor();
    test_switches();
    test_link_faults();
    test_flash();
    test_usb_packets();
    test_fault_spec();
    return simtest_result("test_sim_parts");
}
