/* SPDX-License-Identifier: MIT */
/* Simulator over three paths for the host tests: in process, a daemon on a socket, or USB via umockdev. */
#define _POSIX_C_SOURCE 200809L
#include "simpath.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *names[] = {"inproc", "socket", "usb"};

const char *simpath_name(const simpath *p)
{
    return names[p->kind];
}

/* Start filtercam-sim on a private socket and wait for its ready line. */
static int start_daemon(simpath *p, const char *exe)
{
    int fds[2];
    if (pipe(fds)) {
        return -1;
    }
    pid_t pid = fork();
    if (pid < 0) {
        return -1;
    }
    if (pid == 0) {
        dup2(fds[1], 1);
        close(fds[0]);
        execl(exe, exe, "--socket", p->sock, "--flash", p->flash, (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    p->daemon = pid;
    FILE *f = fdopen(fds[0], "r");
    char line[256];
    int ok = f && fgets(line, sizeof line, f) && strstr(line, "listening on");
    if (f) {
        fclose(f);
    }
    return ok ? 0 : -1;
}

int simpath_start(simpath *p, simpath_kind kind, const char *daemon)
{
    memset(p, 0, sizeof *p);
    p->kind = kind;
    snprintf(p->flash, sizeof p->flash, "/tmp/fctest-flash-%d.bin", (int)getpid());
    unlink(p->flash);
    if (kind == PATH_INPROC) {
        struct fcsim_config cfg;
        fcsim_config_default(&cfg, 0);
        cfg.flash_path = p->flash;
        return fcsim_create(&cfg, &p->sim) == FC_OK ? 0 : -1;
    }
    if (kind == PATH_SOCKET) {
        snprintf(p->sock, sizeof p->sock, "/tmp/fctest-%d.sock", (int)getpid());
        if (!daemon || start_daemon(p, daemon)) {
            return -1;
        }
    } else {
        const char *s = getenv("FILTERCAM_SIM_SOCKET");
        if (!s) {
            return -1;
        }
        snprintf(p->sock, sizeof p->sock, "%s", s);
    }
    return fcsim_client_connect(p->sock, 5000, &p->cli) == FC_OK ? 0 : -1;
}

int simpath_open(simpath *p, int hb_ms, fc_gantry **g)
{
    fc_gantry_options o;
    fc_gantry_options_init(&o);
    o.heartbeat_ms = hb_ms;
    o.event_queue_len = 4096;
    if (p->kind == PATH_INPROC) {
        fc_transport *t = NULL;
        int rc = fc_transport_open_sim(p->sim, &t);
        return rc ? rc : fc_gantry_open_transport(t, &o, g);
    }
    char spec[128];
    snprintf(spec, sizeof spec, "socket:%s", p->sock);
    o.transport = p->kind == PATH_SOCKET ? spec : "usb";
    return fc_gantry_open(&o, g);
}

void simpath_stop(simpath *p)
{
    fcsim_destroy(p->sim);
    fcsim_client_close(p->cli);
    if (p->daemon > 0) {
        kill(p->daemon, SIGTERM);
        waitpid(p->daemon, NULL, 0);
    }
    unlink(p->flash);
}

int sp_info(simpath *p, struct fcsim_info *info)
{
    return p->sim ? fcsim_info(p->sim, info) : fcsim_client_info(p->cli, 0, info, NULL, 0);
}

int sp_axis(simpath *p, unsigned axis, struct fcsim_axis_state *out)
{
    return p->sim ? fcsim_axis(p->sim, axis, out) : fcsim_client_axis(p->cli, 0, axis, out);
}

int sp_inject(simpath *p, const char *spec)
{
    char err[160] = "";
    int rc = p->sim ? fcsim_inject_spec(p->sim, spec, err, sizeof err)
                    : fcsim_client_inject_spec(p->cli, 0, spec, err, sizeof err);
    if (rc < 0) {
        fprintf(stderr, "inject '%s': %s\n", spec, err);
    }
    return rc;
}

int sp_advance(simpath *p, uint64_t us)
{
    return p->sim ? fcsim_advance(p->sim, us) : fcsim_client_advance(p->cli, 0, us, NULL);
}

int sp_trigger_count(simpath *p, uint64_t *n)
{
    if (p->sim) {
        *n = fcsim_trigger_count(p->sim);
        return 0;
    }
    return fcsim_client_trigger_count(p->cli, 0, n);
}

int sp_trigger_log(simpath *p, uint64_t first, struct fcsim_trigger_pulse *out, size_t cap)
{
    return p->sim ? fcsim_trigger_log(p->sim, first, out, cap) : fcsim_client_trigger_log(p->cli, 0, first, out, cap);
}

int sp_io(simpath *p, struct fcsim_io_state *io)
{
    return p->sim ? fcsim_io(p->sim, io) : fcsim_client_io(p->cli, 0, io);
}

int sp_set_input(simpath *p, unsigned input, bool value)
{
    return p->sim ? fcsim_set_input(p->sim, input, value) : fcsim_client_set_input(p->cli, 0, input, value);
}
