/* The simulated USB device through the public API: descriptors from the protocol's tables, standard, DFU run-time
 * and MS OS 2.0 requests, configuration, and the firmware's own REBOOT / DETACH commands.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "simtest.h"

static int ctl(struct fcsim *s, uint8_t rt, uint8_t req, uint16_t value, uint16_t index, uint16_t len, uint8_t *data)
{
    struct fcsim_setup st = {rt, req, value, index, len};
    return fcsim_control(s, &st, data);
}

static void test_descriptors(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 0);
    CHECK(fcsim_uid_from_serial("00360025DEADBEEF01234567", cfg.uid) == FC_OK, "uid");
    struct fcsim *s;
    CHECK(fcsim_create(&cfg, &s) == FC_OK, "create");
    uint8_t d[512];
    CHECK(ctl(s, 0x80, 6, 0x0100, 0, 64, d) == 18 && memcmp(d, fcp_usb_device_desc, 18) == 0, "device descriptor");
    CHECK(ctl(s, 0x80, 6, 0x0100, 0, 8, d) == 8, "short read of the device descriptor (first 8 bytes)");
    CHECK(ctl(s, 0x80, 6, 0x0200, 0, 255, d) == FCP_USB_CONFIG_DESC_LEN &&
              memcmp(d, fcp_usb_config_desc, FCP_USB_CONFIG_DESC_LEN) == 0,
          "configuration descriptor");
    CHECK(ctl(s, 0x80, 6, 0x0F00, 0, 255, d) == FCP_USB_BOS_DESC_LEN, "BOS");
    CHECK(ctl(s, 0x80, 6, 0x0300, 0, 255, d) == 4 && d[2] == 0x09 && d[3] == 0x04, "language ids: en-US");
    int n = ctl(s, 0x80, 6, 0x0303, 0x0409, 255, d);
    char serial[32] = "";
    for (int i = 2; i + 1 < n && (i - 2) / 2 < 31; i += 2) {
        serial[(i - 2) / 2] = (char)d[i];
    }
    CHECK(n == (int)FCP_USB_SERIAL_DESC_LEN && strcmp(serial, "00360025DEADBEEF01234567") == 0, "serial '%s'", serial);
    uint8_t all[256];
    CHECK(fcsim_descriptors(s, all, sizeof all) == 18 + FCP_USB_CONFIG_DESC_LEN &&
              memcmp(all, fcp_usb_device_desc, 18) == 0 &&
              memcmp(all + 18, fcp_usb_config_desc, FCP_USB_CONFIG_DESC_LEN) == 0,
          "sysfs descriptors layout");
    CHECK(ctl(s, 0xC0, FCP_USB_MS_VENDOR_CODE, 0, FCP_USB_MS_OS_20_DESCRIPTOR_INDEX, 255, d) ==
                  FCP_USB_MSOS20_SET_LEN &&
              memcmp(d, fcp_usb_msos20_set, FCP_USB_MSOS20_SET_LEN) == 0,
          "MS OS 2.0 descriptor set");
    CHECK(ctl(s, 0xC0, FCP_USB_MS_VENDOR_CODE, 0, 5, 255, d) == FC_ERR_STALL, "other vendor index stalls");
    CHECK(ctl(s, 0x80, 6, 0x0600, 0, 10, d) == FC_ERR_STALL, "device qualifier stalls (full speed only)");
    CHECK(ctl(s, 0x80, 0, 0, 0, 2, d) == 2 && d[0] == 0 && d[1] == 0, "GET_STATUS: bus powered");
    CHECK(ctl(s, 0x80, 8, 0, 0, 1, d) == 1 && d[0] == 1, "configured");
    CHECK(ctl(s, 0x81, 10, 0, FCP_USB_IF_DFU, 1, d) == 1 && d[0] == 0, "GET_INTERFACE");
    CHECK(ctl(s, 0x01, 11, 1, 0, 0, d) == FC_ERR_STALL, "no alternate setting 1");
    CHECK(ctl(s, 0x00, 9, 0, 0, 0, d) == 0, "unconfigure");
    CHECK(fcsim_bulk_in(s, d, 64) == FC_ERR_NO_DEVICE && fcsim_bulk_out(s, d, 1) == FC_ERR_NO_DEVICE,
          "no bulk endpoints unconfigured");
    CHECK(ctl(s, 0x00, 9, 2, 0, 0, d) == FC_ERR_STALL, "no configuration 2");
    CHECK(ctl(s, 0x00, 9, 1, 0, 0, d) == 0, "configure");
    CHECK(ctl(s, 0xA1, FCP_DFU_REQ_GETSTATE, 0, FCP_USB_IF_DFU, 1, d) == 1 && d[0] == FCP_DFU_STATE_APP_IDLE,
          "appIDLE");
    CHECK(ctl(s, 0xA1, FCP_DFU_REQ_GETSTATUS, 0, FCP_USB_IF_DFU, 6, d) == 6 && d[0] == 0 &&
              d[4] == FCP_DFU_STATE_APP_IDLE,
          "DFU_GETSTATUS");
    CHECK(ctl(s, 0xA1, FCP_DFU_REQ_GETSTATE, 0, FCP_USB_IF_PROTOCOL, 1, d) == FC_ERR_STALL, "DFU only on interface 1");
    struct fcsim_info info;
    CHECK(ctl(s, 0x21, FCP_DFU_REQ_DETACH, 1000, FCP_USB_IF_DFU, 0, d) == 0, "DFU_DETACH");
    fcsim_info(s, &info);
    CHECK(!info.attached && info.bootloader, "left for the bootloader");
    CHECK(ctl(s, 0x80, 6, 0x0100, 0, 18, d) == FC_ERR_NO_DEVICE, "gone from the bus");
    CHECK(fcsim_run(s, 0) == FC_OK && fcsim_advance(s, 1000000) == FC_OK, "time passes");
    fcsim_info(s, &info);
    CHECK(info.bootloader && !info.attached, "stays in the bootloader");
    CHECK(fcsim_inject_spec(s, "power-loss", NULL, 0) == FC_OK && fcsim_advance(s, 10000) == FC_OK, "power cycle");
    fcsim_info(s, &info);
    CHECK(!info.bootloader && info.attached && info.boots == 2, "back in the application");
    CHECK(ctl(s, 0x21, FCP_DFU_REQ_DETACH, 1000, FCP_USB_IF_DFU, 0, d) == 0, "DFU_DETACH again");
    CHECK(fcsim_inject_spec(s, "reset", NULL, 0) == FC_OK && fcsim_advance(s, 30000) == FC_OK,
          "reset (the ROM's jump)");
    CHECK(ctl(s, 0x80, 6, 0x0100, 0, 18, d) == 18, "GET_DESCRIPTOR after the new boot");
    fcsim_info(s, &info);
    CHECK(!info.bootloader && info.attached, "the last detach does not send the new boot away");
    fcsim_destroy(s);
}

static void test_reboot_and_detach_commands(void)
{
    struct fcsim_config cfg;
    fcsim_config_default(&cfg, 1);
    struct simhost h;
    CHECK(sh_open(&h, &cfg) == FC_OK && sh_identify(&h, NULL), "create");
    struct fcsim_info info;
    fcsim_info(h.sim, &info);
    uint32_t gen = info.usb_generation;
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_REBOOT, 0);
    m.u.reboot.magic = FCP_REBOOT_MAGIC;
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_ACK, "REBOOT acknowledged before the reset");
    sh_pump(&h, 100000);
    sh_pump(&h, 100000);
    fcsim_info(h.sim, &info);
    CHECK(info.boots == 2 && info.attached && info.usb_generation > gen, "rebooted and enumerated again");
    fcp_stream_init(&h.rx);
    CHECK(sh_identify(&h, NULL), "identify after reboot");
    fcp_msg_init(&m, FCP_MSG_DETACH, 0);
    m.u.detach.magic = FCP_DETACH_MAGIC;
    CHECK(sh_call(&h, &m, NULL) == FCP_MSG_ACK, "DETACH acknowledged");
    sh_pump(&h, 100000);
    fcsim_info(h.sim, &info);
    CHECK(info.bootloader && !info.attached, "in the bootloader after DETACH");
    sh_close(&h);
}

static void test_bad_config(void)
{
    struct fcsim_config cfg;
    struct fcsim *s = NULL;
    fcsim_config_default(&cfg, 0);
    cfg.axes = 5;
    CHECK(fcsim_create(&cfg, &s) == FC_ERR_INVALID_ARGUMENT && !s, "5 axes refused");
    fcsim_config_default(&cfg, 0);
    cfg.axis[1].steps_per_mm = 0;
    CHECK(fcsim_create(&cfg, &s) == FC_ERR_INVALID_ARGUMENT, "zero steps/mm refused");
    fcsim_config_default(&cfg, 0);
    cfg.axis[0].start_mm = 400;
    CHECK(fcsim_create(&cfg, &s) == FC_ERR_INVALID_ARGUMENT, "start outside the stops refused");
    fcsim_config_default(&cfg, 0);
    cfg.faults = "drop=2";
    CHECK(fcsim_create(&cfg, &s) == FC_ERR_INVALID_ARGUMENT, "bad fault plan refused");
    fcsim_config_default(&cfg, 0);
    cfg.flash_path = "/nonexistent-dir/x.flash";
    CHECK(fcsim_create(&cfg, &s) == FC_ERR_IO && !s, "flash file in a missing directory refused at once");
    cfg.flash_path = "/dev/null";
    CHECK(fcsim_create(&cfg, &s) == FC_ERR_FORMAT, "a flash 'file' that is not one is refused");
    fcsim_config_default(&cfg, 0);
    CHECK(fcsim_create(&cfg, &s) == FC_OK, "create");
    char err[128] = "";
    CHECK(fcsim_inject_spec(s, "missed-steps=3:0.5", err, sizeof err) == FC_ERR_INVALID_ARGUMENT && strstr(err, "axis"),
          "axis 3 of a 3-axis controller: %s", err);
    CHECK(fcsim_inject_spec(s, "drop=0.5,bogus", err, sizeof err) == FC_ERR_INVALID_ARGUMENT && strstr(err, "bogus"),
          "unknown item named: %s", err);
    struct fcsim_info info;
    fcsim_info(s, &info);
    CHECK(info.dropped_out == 0, "nothing applied from a rejected plan");
    uint8_t b[1];
    CHECK(fcsim_bulk_out(s, b, 1) == 1, "link clean");
    char small[8];
    CHECK(fcsim_serial(s, small, sizeof small) == FC_ERR_INVALID_ARGUMENT, "small buffer");
    fcsim_destroy(s);
}

int main(void)
{
    test_descriptors();
    test_reboot_and_detach_commands();
    test_bad_config();
    return simtest_result("test_sim_usb");
}
