/* filtercam-sim as a process: arguments, the socket (mode 0600, never over a live one, stale replaced, removed on
 * SIGTERM), two clients and interface claims, the socket protocol's session rules, flash across daemon restarts.
 * Usage: test_sim_daemon PATH-TO-filtercam-sim
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "fcsim/client.h"
#include "simtest.h"

extern char **environ;
static const char *daemon_path;
static char dir[] = "/tmp/fcsim-daemon-XXXXXX";

struct proc {
    pid_t pid;
    int out, err; /* read ends */
};

static int spawn(struct proc *p, const char *const *args)
{
    int o[2], e[2];
    if (pipe2(o, O_CLOEXEC) || pipe2(e, O_CLOEXEC)) {
        return -1;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, o[1], 1);
    posix_spawn_file_actions_adddup2(&fa, e[1], 2);
    char *argv[32];
    int n = 0;
    argv[n++] = (char *)daemon_path;
    for (; args[n - 1] && n < 31; n++) {
        argv[n] = (char *)args[n - 1];
    }
    argv[n] = NULL;
    int rc = posix_spawn(&p->pid, daemon_path, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    close(o[1]);
    close(e[1]);
    p->out = o[0];
    p->err = e[0];
    return rc;
}

/* Read a line (up to cap) from fd within timeout_ms; returns its length or -1. */
static int read_line(int fd, char *buf, size_t cap, int timeout_ms)
{
    size_t n = 0;
    while (n + 1 < cap) {
        struct pollfd pfd = {fd, POLLIN, 0};
        if (poll(&pfd, 1, timeout_ms) <= 0) {
            break;
        }
        char c;
        if (read(fd, &c, 1) != 1) {
            break;
        }
        if (c == '\n') {
            break;
        }
        buf[n++] = c;
    }
    buf[n] = '\0';
    return n ? (int)n : -1;
}

static int wait_exit(struct proc *p)
{
    int st = 0;
    for (int i = 0; i < 1000; i++) { /* 10 s */
        pid_t r = waitpid(p->pid, &st, WNOHANG);
        if (r == p->pid) {
            close(p->out);
            close(p->err);
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        }
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
    }
    kill(p->pid, SIGKILL);
    waitpid(p->pid, &st, 0);
    return -1;
}

/* Run with args; expect exit code `code` and (for errors) one line on stderr starting with the program name. */
static void expect_exit(const char *const *args, int code, const char *what)
{
    struct proc p;
    CHECK(spawn(&p, args) == 0, "spawn");
    char line[512] = "", more[64] = "";
    if (code == 2 || code == 1) {
        CHECK(read_line(p.err, line, sizeof line, 5000) > 0 && strncmp(line, "filtercam-sim: error: ", 22) == 0,
              "%s: error line '%s'", what, line);
        CHECK(read_line(p.err, more, sizeof more, 200) < 0, "%s: a single line, got also '%s'", what, more);
    } else {
        CHECK(read_line(p.out, line, sizeof line, 5000) > 0, "%s: output", what);
    }
    int rc = wait_exit(&p);
    CHECK(rc == code, "%s: exit %d, expected %d", what, rc, code);
}

static void test_arguments(void)
{
    expect_exit((const char *const[]){"--help", NULL}, 0, "--help");
    expect_exit((const char *const[]){"--version", NULL}, 0, "--version");
    const char *const bad[][4] = {
        {"--axes", "7", NULL}, {"--axes", "x", NULL},  {"--controllers", "0", NULL}, {"--controllers", "17", NULL},
        {"--bogus", NULL},     {"--socket", NULL},     {"--faults", "drop=2", NULL}, {"--serial", "XYZ", NULL},
        {"stray", NULL},       {"--seed", "-3", NULL}, {"--flash", "", NULL},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        expect_exit(bad[i], 2, bad[i][0]);
    }
    expect_exit((const char *const[]){"--flash", "a", "--flash", "a", NULL}, 2, "same flash twice");
    expect_exit((const char *const[]){"--controllers", "1", "--serial", "1", "--serial", "2", NULL}, 2,
                "more serials than controllers");
    char sock[96];
    snprintf(sock, sizeof sock, "%s/dup.sock", dir);
    expect_exit(
        (const char *const[]){"--socket", sock, "--controllers", "2", "--serial", "0053494D4643000100000001", NULL}, 1,
        "a given serial equal to the default of another controller");
    expect_exit((const char *const[]){"--socket", sock, "--flash", "/nonexistent/x", NULL}, 1, "unusable flash path");
}

static int start(struct proc *p, const char *const *args)
{
    if (spawn(p, args) != 0) {
        return -1;
    }
    char line[256];
    if (read_line(p->out, line, sizeof line, 10000) < 0 || !strstr(line, "listening on")) {
        return -1;
    }
    return 0;
}

/* Send request m to controller idx over the socket and wait for its answer (same seq) into *rsp. */
static bool socket_call(struct fcsim_client *c, unsigned idx, const fcp_msg_t *m, fcp_msg_t *rsp)
{
    uint8_t buf[512];
    size_t n;
    fcp_diag_t dg;
    if (!c || fcp_msg_encode(m, buf, sizeof buf, &n, &dg) != FCP_ERR_OK) {
        return false;
    }
    if (fcsim_client_bulk_out(c, idx, buf, n) != (int)n) {
        return false;
    }
    fcp_stream_t rx;
    fcp_stream_init(&rx);
    for (int i = 0; i < 50; i++) {
        int k = fcsim_client_bulk_in(c, idx, buf, sizeof buf, true);
        for (size_t off = 0; k > 0 && off < (size_t)k;) {
            size_t used;
            fcp_frame_t f;
            fcp_err_t e = fcp_stream_feed(&rx, buf + off, (size_t)k - off, &used, &f);
            off += used;
            if (e == FCP_ERR_OK && fcp_msg_from_frame(&f, rsp, &dg) == FCP_ERR_OK && rsp->seq == m->seq &&
                fcp_msg_info(rsp->id)->dir == FCP_DIR_RESPONSE) {
                return true;
            }
        }
    }
    return false;
}

static void test_serving(void)
{
    char sock[96];
    snprintf(sock, sizeof sock, "%s/sim.sock", dir);
    struct proc d;
    CHECK(start(&d, (const char *const[]){"--socket", sock, "--controllers", "2", NULL}) == 0, "daemon ready");
    struct stat st;
    CHECK(lstat(sock, &st) == 0 && S_ISSOCK(st.st_mode) && (st.st_mode & 0777) == 0600, "socket mode %o",
          (unsigned)(st.st_mode & 0777));

    struct fcsim_client *a = NULL, *b = NULL;
    CHECK(fcsim_client_connect(sock, 0, &a) == FC_OK && fcsim_client_connect(sock, 0, &b) == FC_OK, "two clients");
    CHECK(a && b && fcsim_client_count(a) == 2, "two controllers");
    if (!a || !b) {
        return;
    }
    char s0[32], s1[32];
    struct fcsim_info info;
    CHECK(fcsim_client_info(a, 0, &info, s0, sizeof s0) == FC_OK &&
              fcsim_client_info(b, 1, NULL, s1, sizeof s1) == FC_OK && strcmp(s0, s1) != 0,
          "distinct serials %s %s", s0, s1);
    CHECK(info.attached && info.axes == 3, "attached, 3 axes");
    CHECK(fcsim_client_claim(a, 0) == FC_OK, "A claims 0");
    CHECK(fcsim_client_claim(b, 0) == FC_ERR_BUSY, "B cannot claim 0");
    CHECK(fcsim_client_claim(b, 1) == FC_OK, "B claims 1");
    uint8_t buf[256];
    CHECK(fcsim_client_bulk_out(b, 0, buf, 1) == FC_ERR_BUSY &&
              fcsim_client_bulk_in(b, 0, buf, 64, true) == FC_ERR_BUSY,
          "no bulk traffic without the claim");
    /* A does a protocol round trip on controller 0 while B watches its head. */
    fcp_msg_t m, r = {0};
    fcp_msg_init(&m, FCP_MSG_IDENTIFY, 77);
    m.u.identify.host_major = FCP_PROTO_MAJOR;
    CHECK(socket_call(a, 0, &m, &r) && r.id == FCP_MSG_IDENTIFY_RSP, "IDENTIFY answered through the daemon");
    struct fcsim_axis_state ax;
    CHECK(fcsim_client_axis(b, 0, 0, &ax) == FC_OK && ax.mm == 100.0, "B observes controller 0's head: %.3f", ax.mm);
    CHECK(fcsim_client_axis(b, 0, 3, &ax) == FC_ERR_RANGE, "axis 3 of 3");
    CHECK(fcsim_client_info(b, 2, NULL, NULL, 0) == FC_ERR_RANGE, "controller 2 of 2");
    uint64_t now = 0;
    CHECK(fcsim_client_advance(b, 1, 5000, &now) == FC_OK && now >= 5000, "advance controller 1: %llu",
          (unsigned long long)now);
    char err[128] = "";
    CHECK(fcsim_client_inject_spec(b, 0, "drop=7", err, sizeof err) == FC_ERR_INVALID_ARGUMENT && strstr(err, "drop"),
          "fault error message over the socket: %s", err);
    CHECK(fcsim_client_inject_spec(b, 1, "unplug", err, sizeof err) == FC_OK, "unplug 1");
    CHECK(fcsim_client_info(b, 1, &info, NULL, 0) == FC_OK && !info.attached, "1 unplugged");
    struct fcsim_setup setup = {0x80, 6, 0x0100, 0, 18};
    CHECK(fcsim_client_control(b, 0, &setup, buf) == 18 && memcmp(buf, fcp_usb_device_desc, 18) == 0,
          "control transfer over the socket");
    CHECK(fcsim_client_control(b, 1, &setup, buf) == FC_ERR_NO_DEVICE, "no control to an unplugged device");
    /* B holds no claim on controller 0, yet the safety channel (vendor requests to the device) reaches it. */
    struct fcsim_setup get_status = {FCP_USB_RT_VENDOR_IN, FCP_USB_REQ_STATUS, 0, 0, 64};
    struct fcsim_setup estop = {FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, FCP_MSG_ESTOP, 0, 0};
    struct fcsim_setup move = {FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, FCP_MSG_MOVE, 0, 0};
    fcp_msg_t status;
    CHECK(fcsim_client_control(b, 0, &get_status, buf) == 36 &&
              fcp_msg_unpack(FCP_MSG_STATUS_RSP, buf, 36, &status, NULL) == FCP_ERR_OK &&
              status.u.status_rsp.state == FCP_STATE_UNHOMED,
          "status of a claimed controller through the safety channel");
    CHECK(fcsim_client_control(b, 0, &move, buf) == FC_ERR_STALL, "only STOP and ESTOP");
    CHECK(fcsim_client_control(b, 0, &estop, buf) == 0, "ESTOP from the second client");
    CHECK(fcsim_client_control(b, 0, &get_status, buf) == 36 &&
              fcp_msg_unpack(FCP_MSG_STATUS_RSP, buf, 36, &status, NULL) == FCP_ERR_OK &&
              status.u.status_rsp.state == FCP_STATE_ESTOP,
          "executed at once: ESTOP");
    fcsim_client_close(a); /* releases its claim */
    CHECK(fcsim_client_claim(b, 0) == FC_OK, "the claim died with its connection");

    /* Session rules on a raw connection: the first request must be HELLO. */
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    struct sockaddr_un addr = {.sun_family = AF_UNIX};
    strcpy(addr.sun_path, sock);
    CHECK(connect(fd, (struct sockaddr *)&addr, sizeof addr) == 0, "raw connect");
    const uint8_t req[12] = {0, 0, 0, 0, 0x02, 0x00, 0, 0, 9, 0, 0, 0}; /* INFO before HELLO */
    CHECK(write(fd, req, sizeof req) == (ssize_t)sizeof req, "send");
    uint8_t rsp[32];
    ssize_t k = read(fd, rsp, sizeof rsp);
    CHECK(k == 16 && rsp[4] == 0x02 && rsp[5] == 0x80 && rsp[8] == 9 &&
              (int32_t)(rsp[12] | rsp[13] << 8 | rsp[14] << 16 | (uint32_t)rsp[15] << 24) == FC_ERR_PROTOCOL,
          "PROTO answer (%zd bytes)", k);
    CHECK(read(fd, rsp, sizeof rsp) == 0, "then the daemon closes the connection");
    close(fd);

    /* A second daemon must not take over the live socket. */
    struct proc d2;
    CHECK(spawn(&d2, (const char *const[]){"--socket", sock, NULL}) == 0, "spawn second");
    char line[256] = "";
    CHECK(read_line(d2.err, line, sizeof line, 5000) > 0 && strstr(line, "in use"), "refused: %s", line);
    CHECK(wait_exit(&d2) == 1, "second daemon exits 1");
    CHECK(fcsim_client_info(b, 0, NULL, NULL, 0) == FC_OK, "the first still serves");

    fcsim_client_close(b);
    kill(d.pid, SIGTERM);
    CHECK(wait_exit(&d) == 0, "clean exit on SIGTERM");
    CHECK(lstat(sock, &st) != 0 && errno == ENOENT, "socket removed");
}

static void test_socket_files(void)
{
    char path[96];
    snprintf(path, sizeof path, "%s/stale.sock", dir);
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    struct sockaddr_un addr = {.sun_family = AF_UNIX};
    strcpy(addr.sun_path, path);
    CHECK(bind(fd, (struct sockaddr *)&addr, sizeof addr) == 0, "stale socket");
    close(fd); /* nobody listens any more */
    struct proc d;
    CHECK(spawn(&d, (const char *const[]){"--socket", path, "--quiet", NULL}) == 0, "spawn --quiet");
    struct fcsim_client *c = NULL;
    for (int i = 0; i < 500 && fcsim_client_connect(path, 0, &c) != FC_OK; i++) {
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
    }
    CHECK(c != NULL, "stale socket replaced, daemon reachable");
    fcsim_client_close(c);
    kill(d.pid, SIGINT);
    char line[64];
    CHECK(read_line(d.out, line, sizeof line, 5000) < 0, "--quiet printed '%s'", line);
    CHECK(wait_exit(&d) == 0, "clean exit on SIGINT");
    unlink(path);

    snprintf(path, sizeof path, "%s/file", dir);
    int f = open(path, O_CREAT | O_WRONLY, 0644);
    CHECK(f >= 0 && write(f, "keep", 4) == 4, "a regular file");
    close(f);
    expect_exit((const char *const[]){"--socket", path, NULL}, 1, "not a socket");
    struct stat st;
    CHECK(stat(path, &st) == 0 && st.st_size == 4, "the file is untouched");
    unlink(path);
}

/* Configuration saved through the daemon survives a daemon restart (--flash). */
static void test_flash_restart(void)
{
    char sock[96], flash[96];
    snprintf(sock, sizeof sock, "%s/f.sock", dir);
    snprintf(flash, sizeof flash, "%s/ctrl0.flash", dir);
    int32_t seen = -1;
    for (int round = 0; round < 2; round++) {
        struct proc d;
        CHECK(start(&d, (const char *const[]){"--socket", sock, "--flash", flash, NULL}) == 0, "daemon %d", round);
        struct fcsim_client *c = NULL;
        CHECK(fcsim_client_connect(sock, 0, &c) == FC_OK && fcsim_client_claim(c, 0) == FC_OK, "connect");
        fcp_msg_t m;
        if (round == 0) {
            fcp_msg_init(&m, FCP_MSG_CONFIG_WRITE, 1);
            m.u.config_write.key = FCP_CFG_QUEUE_LOW_MARK;
            m.u.config_write.value = 6;
        } else {
            fcp_msg_init(&m, FCP_MSG_CONFIG_READ, 1);
            m.u.config_read.key = FCP_CFG_QUEUE_LOW_MARK;
        }
        for (int step = 0; step < (round == 0 ? 2 : 1); step++) {
            if (step == 1) {
                fcp_msg_init(&m, FCP_MSG_CONFIG_SAVE, 2);
            }
            fcp_msg_t r = {0};
            CHECK(socket_call(c, 0, &m, &r) && r.id != FCP_MSG_ERROR, "answer in round %d step %d", round, step);
            if (r.id == FCP_MSG_CONFIG_VALUE) {
                seen = r.u.config_value.value;
            }
        }
        fcsim_client_close(c);
        kill(d.pid, SIGTERM);
        CHECK(wait_exit(&d) == 0, "exit");
    }
    CHECK(seen == 6, "saved value read back after the restart: %d", (int)seen);
    unlink(flash);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s PATH-TO-filtercam-sim\n", argv[0]);
        return 2;
    }
    daemon_path = argv[1];
    signal(SIGPIPE, SIG_IGN);
    if (!mkdtemp(dir)) {
        return 2;
    }
    test_arguments();
    test_serving();
    test_socket_files();
    test_flash_restart();
    CHECK(rmdir(dir) == 0, "nothing left behind in %s", dir);
    return simtest_result("test_sim_daemon");
}
