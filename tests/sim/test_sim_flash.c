/* Configuration flash of the simulated board: persisted to a file across restarts, and a power cut at every byte
 * of a save (and during the erase) always leaves a valid configuration — the old one or the new one.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "simtest.h"

static int config_write(struct simhost *h, uint16_t key, int32_t value)
{
    fcp_msg_t m, r;
    fcp_msg_init(&m, FCP_MSG_CONFIG_WRITE, 0);
    m.u.config_write.key = key;
    m.u.config_write.value = value;
    return sh_call(h, &m, &r) == FCP_MSG_CONFIG_VALUE && r.u.config_value.value == value ? 0 : -1;
}

static bool config_read(struct simhost *h, uint16_t key, int32_t *value)
{
    fcp_msg_t m, r;
    fcp_msg_init(&m, FCP_MSG_CONFIG_READ, 0);
    m.u.config_read.key = key;
    if (sh_call(h, &m, &r) != FCP_MSG_CONFIG_VALUE) {
        return false;
    }
    *value = r.u.config_value.value;
    return true;
}

static int config_save(struct simhost *h)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_CONFIG_SAVE, 0);
    return sh_call(h, &m, NULL);
}

static uint32_t boots(struct simhost *h)
{
    struct fcsim_info info;
    fcsim_info(h->sim, &info);
    return info.boots;
}

/* After a reboot the host starts a new session (the old decoder state and events are meaningless). */
static void new_session(struct simhost *h)
{
    fcp_stream_init(&h->rx);
    sh_clear_events(h);
    CHECK(sh_identify(h, NULL), "identify after reboot");
}

static void test_survives_restart(const char *path)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    cfg.flash_path = path;
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK, "create with a new flash file");
    CHECK(sh_identify(&h, NULL) && sh_configure(&h, 0, 1234), "configure");
    CHECK(config_write(&h, FCP_CFG_QUEUE_LOW_MARK, 5) == 0, "write");
    CHECK(config_save(&h) == FCP_MSG_ACK, "save");
    sh_close(&h);
    struct stat st;
    CHECK(stat(path, &st) == 0 && st.st_size == 2 * 16384 && (st.st_mode & 0777) == 0600, "file: size %lld mode %o",
          (long long)st.st_size, (unsigned)(st.st_mode & 0777));
    CHECK(sh_open(&h, &cfg) == FC_OK, "create again from the file");
    CHECK(sh_identify(&h, NULL), "identify");
    int32_t v = 0;
    CHECK(config_read(&h, FCP_CFG_QUEUE_LOW_MARK, &v) && v == 5, "device key survived: %d", (int)v);
    CHECK(config_read(&h, FCP_CFG_AXIS(0, 12), &v) && v == 1234, "axis settle survived: %d", (int)v);
    fcp_status_rsp_msg_t s;
    CHECK(sh_status(&h, &s) && s.fault == FCP_FAULT_NONE && s.state == FCP_STATE_UNHOMED, "state %u fault %u", s.state,
          s.fault);
    sh_close(&h);
}

/* Cut the power after `cut` programmed bytes of a save of value `next` over the saved `base`. Returns true if the
 * cut happened (the save did not complete). */
static bool cut_save(struct simhost *h, uint64_t cut, int32_t base, int32_t next, bool erase)
{
    char spec[64];
    snprintf(spec, sizeof spec, erase ? "power-loss-erase=%llu" : "power-loss-flash=%llu", (unsigned long long)cut);
    CHECK(config_write(h, FCP_CFG_QUEUE_LOW_MARK, next) == 0, "write %d", (int)next);
    CHECK(fcsim_inject_spec(h->sim, spec, NULL, 0) == FC_OK, "arm %s", spec);
    uint32_t before = boots(h);
    int rsp = config_save(h);
    bool cut_happened = boots(h) != before;
    if (cut_happened) {
        CHECK(rsp != FCP_MSG_ACK, "no ACK for a save cut at %llu", (unsigned long long)cut);
        new_session(h);
    } else {
        CHECK(rsp == FCP_MSG_ACK, "complete save acknowledged");
    }
    int32_t v = -1;
    CHECK(config_read(h, FCP_CFG_QUEUE_LOW_MARK, &v), "read after cut %llu", (unsigned long long)cut);
    if (cut_happened) {
        CHECK(v == base || v == next, "cut at %llu: value %d is neither old %d nor new %d", (unsigned long long)cut,
              (int)v, (int)base, (int)next);
    } else {
        CHECK(v == next, "completed save: %d", (int)v);
    }
    fcp_status_rsp_msg_t s;
    CHECK(sh_status(h, &s) && s.fault != FCP_FAULT_CONFIG_CORRUPT, "cut at %llu left a corrupt configuration",
          (unsigned long long)cut);
    int32_t settle = 0;
    CHECK(config_read(h, FCP_CFG_AXIS(0, 12), &settle) && settle == 1234, "axis kept: %d", (int)settle);
    /* Restore the baseline with a complete save. */
    if (cut_happened && v != base) {
        CHECK(config_write(h, FCP_CFG_QUEUE_LOW_MARK, base) == 0 && config_save(h) == FCP_MSG_ACK, "restore base");
    } else if (!cut_happened) {
        /* The cut is still armed for the bytes the save did not reach: move it out of the way (re-arming replaces). */
        CHECK(fcsim_inject_spec(h->sim, erase ? "power-loss-erase=1000000" : "power-loss-flash=1000000000", NULL, 0) ==
                  FC_OK,
              "re-arm far away");
        CHECK(config_write(h, FCP_CFG_QUEUE_LOW_MARK, base) == 0 && config_save(h) == FCP_MSG_ACK, "restore base");
    }
    return cut_happened;
}

static void test_power_cut_every_offset(const char *path)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 1);
    cfg.flash_path = path;
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK, "create");
    CHECK(sh_identify(&h, NULL) && sh_configure(&h, 0, 1234), "configure");
    CHECK(config_write(&h, FCP_CFG_QUEUE_LOW_MARK, 3) == 0 && config_save(&h) == FCP_MSG_ACK, "baseline");
    uint64_t k = 0;
    int cuts = 0;
    for (; k < 65536; k++) {
        if (!cut_save(&h, k, 3, 9, false)) {
            break;
        }
        cuts++;
        if (simtest_failures > 20) {
            break;
        }
    }
    CHECK(cuts > 64, "a save programs more than 64 bytes (cut at %d offsets)", cuts);
    printf("power cut at each of the %d programmed bytes of a save: configuration always valid\n", cuts);
    /* A cut during the erase of the slot being written (twice: saves alternate between the two slots). */
    for (int i = 0; i < 2; i++) {
        CHECK(cut_save(&h, 1, 3, 11, true), "erase cut, save %d", i);
    }
    sh_close(&h);
    /* And the file still holds a valid configuration for a fresh start. */
    CHECK(sh_open(&h, &cfg) == FC_OK && sh_identify(&h, NULL), "restart");
    int32_t v = -1;
    CHECK(config_read(&h, FCP_CFG_QUEUE_LOW_MARK, &v) && (v == 3 || v == 11), "after restart %d", (int)v);
    sh_close(&h);
}

int main(void)
{
    char dir[] = "/tmp/fcsim-flashtest-XXXXXX";
    if (!mkdtemp(dir)) {
        return 2;
    }
    char a[64], b[64];
    snprintf(a, sizeof a, "%s/a.flash", dir);
    snprintf(b, sizeof b, "%s/b.flash", dir);
    test_survives_restart(a);
    test_power_cut_every_offset(b);
    unlink(a);
    unlink(b);
    CHECK(rmdir(dir) == 0, "only the flash files were created");
    return simtest_result("test_sim_flash");
}
