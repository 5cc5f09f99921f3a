/* A plain libusb program against the simulated controller presented by umockdev (run it under
 * sim/umockdev/run.py): enumerate by VID/PID, read the serial string, the configuration with its DFU functional
 * descriptor and the MS OS 2.0 set, claim interface 0, do a protocol IDENTIFY round trip over bulk transfers, and
 * follow an unplug and replug of the simulated cable.
 * SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include <libusb.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fcsim/client.h"
#include "simtest.h"

#define TIMEOUT_MS 2000

/* The DFU functional descriptor (type 0x21) inside the configuration's extra bytes of interface 1. */
static const unsigned char *find_dfu_functional(const struct libusb_config_descriptor *cfg)
{
    for (int i = 0; i < cfg->bNumInterfaces; i++) {
        const struct libusb_interface_descriptor *alt = &cfg->interface[i].altsetting[0];
        if (alt->bInterfaceClass != 0xFE || alt->bInterfaceSubClass != 1) {
            continue;
        }
        for (int off = 0; off + 2 <= alt->extra_length; off += alt->extra[off]) {
            if (alt->extra[off] == 0) {
                break;
            }
            if (alt->extra[off + 1] == FCP_USB_DT_DFU_FUNCTIONAL) {
                return alt->extra + off;
            }
        }
    }
    return NULL;
}

static int identify(libusb_device_handle *h, fcp_msg_t *rsp)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_IDENTIFY, 0x1234);
    m.u.identify.host_major = FCP_PROTO_MAJOR;
    m.u.identify.host_minor = FCP_PROTO_MINOR;
    uint8_t frame[FCP_MAX_FRAME];
    size_t n;
    fcp_diag_t d;
    if (fcp_msg_encode(&m, frame, sizeof frame, &n, &d) != FCP_ERR_OK) {
        return -1;
    }
    int sent = 0;
    int rc = libusb_bulk_transfer(h, FCP_USB_EP_OUT, frame, (int)n, &sent, TIMEOUT_MS);
    CHECK(rc == 0 && sent == (int)n, "bulk out: %s, %d of %zu", libusb_error_name(rc), sent, n);
    fcp_stream_t st;
    fcp_stream_init(&st);
    for (int tries = 0; tries < 50; tries++) {
        uint8_t in[512];
        int got = 0;
        rc = libusb_bulk_transfer(h, FCP_USB_EP_IN, in, sizeof in, &got, TIMEOUT_MS);
        if (rc == LIBUSB_ERROR_TIMEOUT) {
            continue;
        }
        if (rc != 0) {
            fprintf(stderr, "bulk in: %s\n", libusb_error_name(rc));
            return -1;
        }
        size_t off = 0;
        while (off < (size_t)got) {
            size_t used;
            fcp_frame_t f;
            fcp_err_t e = fcp_stream_feed(&st, in + off, (size_t)got - off, &used, &f);
            off += used;
            if (e != FCP_ERR_OK) {
                continue;
            }
            if (fcp_msg_from_frame(&f, rsp, &d) == FCP_ERR_OK && rsp->id == FCP_MSG_IDENTIFY_RSP &&
                rsp->seq == 0x1234) {
                return 0;
            }
        }
    }
    return -1;
}

static void pause_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Pull the simulated cable: transfers fail with NO_DEVICE; plug it back: the device enumerates again (a new
 * address, found by a fresh libusb context: the harness sends no uevents) and answers. *h and *ctx are replaced. */
static void test_unplug_replug(libusb_context **ctx, libusb_device_handle **h, struct fcsim_client *c)
{
    uint8_t old_addr = libusb_get_device_address(libusb_get_device(*h));
    CHECK(fcsim_client_inject_spec(c, 0, "unplug", NULL, 0) == FC_OK, "unplug");
    int rc = 0;
    for (int i = 0; i < 300; i++) { /* the harness notices within its 10 ms poll */
        uint8_t buf[64];
        int got = 0;
        rc = libusb_bulk_transfer(*h, FCP_USB_EP_IN, buf, sizeof buf, &got, 10);
        if (rc == LIBUSB_ERROR_NO_DEVICE) {
            break;
        }
    }
    CHECK(rc == LIBUSB_ERROR_NO_DEVICE, "transfer after unplug: %s", libusb_error_name(rc));
    libusb_close(*h);
    *h = NULL;
    CHECK(fcsim_client_inject_spec(c, 0, "replug", NULL, 0) == FC_OK, "replug");
    for (int i = 0; i < 300 && !*h; i++) { /* until the re-enumerated device (a new address) is there */
        libusb_exit(*ctx);
        if (libusb_init(ctx) != 0) {
            return;
        }
        *h = libusb_open_device_with_vid_pid(*ctx, FCP_USB_VID, FCP_USB_PID);
        if (*h && libusb_get_device_address(libusb_get_device(*h)) == old_addr) {
            libusb_close(*h);
            *h = NULL;
        }
        if (!*h) {
            pause_ms(10);
        }
    }
    CHECK(*h != NULL, "enumerated again after replug, at a new address");
    if (!*h) {
        return;
    }
    CHECK(libusb_claim_interface(*h, FCP_USB_IF_PROTOCOL) == 0, "claim after replug");
    fcp_msg_t rsp;
    CHECK(identify(*h, &rsp) == 0, "identify after replug");
}

int main(void)
{
    libusb_context *ctx = NULL;
    if (libusb_init(&ctx) != 0) {
        return 2;
    }
    libusb_device_handle *h = libusb_open_device_with_vid_pid(ctx, FCP_USB_VID, FCP_USB_PID);
    CHECK(h != NULL, "no %04x:%04x device found", FCP_USB_VID, FCP_USB_PID);
    if (!h) {
        return simtest_result("sim_usb_identify");
    }
    libusb_device *dev = libusb_get_device(h);
    struct libusb_device_descriptor dd;
    CHECK(libusb_get_device_descriptor(dev, &dd) == 0, "device descriptor");
    CHECK(dd.bcdUSB == FCP_USB_BCD_USB && dd.iSerialNumber == FCP_USB_STRI_SERIAL, "bcdUSB %04x iSerial %u", dd.bcdUSB,
          dd.iSerialNumber);

    unsigned char serial[64] = "";
    int n = libusb_get_string_descriptor_ascii(h, dd.iSerialNumber, serial, sizeof serial);
    CHECK(n == (int)FCP_USB_SERIAL_DIGITS, "serial length %d", n);
    unsigned char product[64] = "";
    n = libusb_get_string_descriptor_ascii(h, dd.iProduct, product, sizeof product);
    CHECK(n > 0 && strcmp((char *)product, FCP_USB_STR_PRODUCT) == 0, "product '%s'", product);

    /* The serial the simulator reports for controller 0 over its socket must be the one USB shows. */
    const char *sock = getenv("FILTERCAM_SIM_SOCKET");
    struct fcsim_client *c = NULL;
    CHECK(sock && fcsim_client_connect(sock, 0, &c) == FC_OK, "connect to the daemon");
    char sim_serial[32] = "";
    if (c) {
        CHECK(fcsim_client_info(c, 0, NULL, sim_serial, sizeof sim_serial) == FC_OK, "info");
    }
    CHECK(strcmp(sim_serial, (char *)serial) == 0, "serial %s vs simulator %s", serial, sim_serial);

    struct libusb_config_descriptor *cfg = NULL;
    CHECK(libusb_get_active_config_descriptor(dev, &cfg) == 0 && cfg, "configuration");
    if (cfg) {
        CHECK(cfg->bNumInterfaces == 2, "interfaces %u", cfg->bNumInterfaces);
        const unsigned char *dfu = find_dfu_functional(cfg);
        CHECK(dfu && dfu[0] == 9 && (dfu[2] & 0x08), "DFU functional descriptor with bitWillDetach");
        libusb_free_config_descriptor(cfg);
    }
    unsigned char set[FCP_USB_MSOS20_SET_LEN];
    n = libusb_control_transfer(h, 0xC0, FCP_USB_MS_VENDOR_CODE, 0, FCP_USB_MS_OS_20_DESCRIPTOR_INDEX, set, sizeof set,
                                TIMEOUT_MS);
    CHECK(n == (int)FCP_USB_MSOS20_SET_LEN && memcmp(set, fcp_usb_msos20_set, sizeof set) == 0, "MS OS 2.0 set (%d)",
          n);
    unsigned char dfu_status[6];
    n = libusb_control_transfer(h, 0xA1, FCP_DFU_REQ_GETSTATUS, 0, FCP_USB_IF_DFU, dfu_status, 6, TIMEOUT_MS);
    CHECK(n == 6 && dfu_status[4] == FCP_DFU_STATE_APP_IDLE, "DFU_GETSTATUS %d state %u", n, dfu_status[4]);
    n = libusb_control_transfer(h, 0x80, 0x06, 0x0600, 0, set, 10, TIMEOUT_MS); /* device qualifier: full speed only */
    CHECK(n == LIBUSB_ERROR_PIPE, "qualifier must stall, got %d", n);

    CHECK(libusb_claim_interface(h, FCP_USB_IF_PROTOCOL) == 0, "claim interface 0");
    fcp_msg_t rsp;
    CHECK(identify(h, &rsp) == 0, "identify round trip");
    char uid_hex[32];
    snprintf(uid_hex, sizeof uid_hex, "%08X%08X%08X", (unsigned)rsp.u.identify_rsp.board_uid[0],
             (unsigned)rsp.u.identify_rsp.board_uid[1], (unsigned)rsp.u.identify_rsp.board_uid[2]);
    CHECK(strcmp(uid_hex, (char *)serial) == 0, "IDENTIFY uid %s vs USB serial %s", uid_hex, serial);
    CHECK(rsp.u.identify_rsp.board_type == FCP_BOARD_SIMULATOR, "board type %u", rsp.u.identify_rsp.board_type);
    /* A second client of the daemon cannot take the interface this process claimed. */
    if (c) {
        CHECK(fcsim_client_claim(c, 0) == FC_ERR_BUSY, "claim held by the USB side");
    }
    if (c) {
        test_unplug_replug(&ctx, &h, c);
    }
    libusb_release_interface(h, FCP_USB_IF_PROTOCOL);
    fcsim_client_close(c);
    libusb_close(h);
    libusb_exit(ctx);
    return simtest_result("sim_usb_identify");
}
