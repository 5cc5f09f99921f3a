/* Host tests of the port's USB stack, control pipe: enumeration, descriptor routing (device, configuration, BOS,
   strings, MS OS 2.0), standard requests, zero-length-packet rules and the DFU run-time interface. */
/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fake_dcd.h"
#include "fcproto/codes.h"

static const uint32_t uid[3] = {0x00360025u, 0x3235510Au, 0x31333732u};
static unsigned detach_calls, config_on, config_off;
static uint8_t safety_ids[8];
static unsigned safety_calls;
static const uint8_t status_payload[36] = {3, 0, 1, 1, 0, 1, 0, 0, 0, 0, 7, 0, 0x20, 0x4E};

static bool on_safety(void *ctx, uint8_t request_id)
{
    (void)ctx;
    if (safety_calls < sizeof safety_ids) {
        safety_ids[safety_calls] = request_id;
    }
    safety_calls++;
    return request_id == FCP_MSG_STOP || request_id == FCP_MSG_ESTOP;
}

static const uint8_t *on_status(void *ctx, uint16_t *len)
{
    (void)ctx;
    *len = sizeof status_payload;
    return status_payload;
}

static size_t take_all(void *ctx, const uint8_t *d, size_t n)
{
    (void)ctx;
    (void)d;
    return n;
}

static void on_detach(void *ctx)
{
    (void)ctx;
    detach_calls++;
}

static void on_configured(void *ctx, bool on)
{
    (void)ctx;
    if (on) {
        config_on++;
    } else {
        config_off++;
    }
}

static void fresh(struct usbd *dev)
{
    const struct usbd_app app = {NULL, take_all, on_detach, on_configured, on_safety, on_status};
    detach_calls = config_on = config_off = safety_calls = 0;
    usbd_init(dev, uid, &app, &fake_dcd_ops, NULL);
    fake_dcd_reset();
    usbd_on_bus_reset(dev);
}

static void test_descriptors(void)
{
    static struct usbd dev;
    fresh(&dev);
    struct ctrl_result r = control(&dev, 0x80, 6, 0x0100, 0, 64);
    EXPECT(!r.stalled);
    EXPECT_EQ(r.len, FCP_USB_DEVICE_DESC_LEN);
    EXPECT(memcmp(r.data, fcp_usb_device_desc, FCP_USB_DEVICE_DESC_LEN) == 0);
    EXPECT_EQ(r.packets, 1);

    /* Windows first asks for 9 bytes of the configuration, then wTotalLength. */
    r = control(&dev, 0x80, 6, 0x0200, 0, 9);
    EXPECT_EQ(r.len, 9);
    EXPECT(memcmp(r.data, fcp_usb_config_desc, 9) == 0);
    r = control(&dev, 0x80, 6, 0x0200, 0, 0xFFFF);
    EXPECT_EQ(r.len, FCP_USB_CONFIG_DESC_LEN);
    EXPECT(memcmp(r.data, fcp_usb_config_desc, FCP_USB_CONFIG_DESC_LEN) == 0);

    r = control(&dev, 0x80, 6, 0x0F00, 0, 255);
    EXPECT_EQ(r.len, FCP_USB_BOS_DESC_LEN);
    EXPECT(memcmp(r.data, fcp_usb_bos_desc, FCP_USB_BOS_DESC_LEN) == 0);

    uint8_t serial[FCP_USB_SERIAL_DESC_LEN];
    EXPECT_EQ(fcp_usb_serial_desc(uid, serial, sizeof serial), FCP_USB_SERIAL_DESC_LEN);
    r = control(&dev, 0x80, 6, 0x0300 | FCP_USB_STRI_SERIAL, FCP_USB_LANGID, 255);
    EXPECT_EQ(r.len, FCP_USB_SERIAL_DESC_LEN);
    EXPECT(memcmp(r.data, serial, FCP_USB_SERIAL_DESC_LEN) == 0);
    EXPECT_EQ(r.data[2], '0'); /* "00360025..." */
    EXPECT_EQ(r.data[8], '6');
    EXPECT_EQ(r.data[14], '2');

    for (uint8_t i = 0; i < FCP_USB_STRI_COUNT; i++) {
        if (i == FCP_USB_STRI_SERIAL) {
            continue;
        }
        uint16_t len = 0;
        const uint8_t *want = fcp_usb_string_desc(i, &len);
        r = control(&dev, 0x80, 6, (uint16_t)(0x0300 | i), FCP_USB_LANGID, 255);
        EXPECT(want != NULL);
        EXPECT_EQ(r.len, len);
        EXPECT(want != NULL && memcmp(r.data, want, len) == 0);
    }
    EXPECT(control(&dev, 0x80, 6, 0x0300 | FCP_USB_STRI_COUNT, FCP_USB_LANGID, 255).stalled);
    EXPECT(control(&dev, 0x80, 6, 0x0600, 0, 10).stalled); /* DEVICE_QUALIFIER: full-speed only */
    EXPECT(control(&dev, 0x80, 6, 0x0700, 0, 10).stalled); /* OTHER_SPEED_CONFIGURATION */
    EXPECT(control(&dev, 0x81, 6, 0x0100, 0, 18).stalled); /* to an interface */

    /* The device still answers after a stall. */
    EXPECT_EQ(control(&dev, 0x80, 6, 0x0100, 0, 18).len, 18);
}

static void test_msos20(void)
{
    static struct usbd dev;
    fresh(&dev);
    struct ctrl_result r = control(&dev, 0xC0, FCP_USB_MS_VENDOR_CODE, 0, FCP_USB_MS_OS_20_DESCRIPTOR_INDEX, 512);
    EXPECT(!r.stalled);
    EXPECT_EQ(r.len, FCP_USB_MSOS20_SET_LEN);
    EXPECT(memcmp(r.data, fcp_usb_msos20_set, FCP_USB_MSOS20_SET_LEN) == 0);
    EXPECT_EQ(r.packets, (FCP_USB_MSOS20_SET_LEN + 63) / 64);
    EXPECT(!r.zlp);
    EXPECT(control(&dev, 0xC0, FCP_USB_MS_VENDOR_CODE, 0, 8, 512).stalled);
    EXPECT(control(&dev, 0xC0, FCP_USB_MS_VENDOR_CODE + 1, 0, 7, 512).stalled);
    EXPECT(control(&dev, 0x40, FCP_USB_MS_VENDOR_CODE, 0, 7, 0).stalled); /* OUT direction */
}

static void test_zlp_rule(void)
{
    static struct usbd dev;
    static uint8_t blob[128];
    for (unsigned i = 0; i < sizeof blob; i++) {
        blob[i] = (uint8_t)i;
    }
    fresh(&dev);
    /* Exactly one full packet, host asked for more: a ZLP must end the data stage. */
    const uint8_t s[8] = {0x80, 6, 0, 1, 0, 0, 100, 0};
    host_setup(&dev, s); /* any request, then override its reply */
    (void)drain_ep0(&dev);
    usbd_control_send(&dev, blob, 64, 100);
    struct ctrl_result r = drain_ep0(&dev);
    EXPECT_EQ(r.len, 64);
    EXPECT_EQ(r.packets, 2);
    EXPECT(r.zlp);
    /* Host asked for exactly that much: no ZLP. */
    usbd_control_send(&dev, blob, 64, 64);
    r = drain_ep0(&dev);
    EXPECT_EQ(r.packets, 1);
    EXPECT(!r.zlp);
    /* Two full packets and a short wLength truncation. */
    usbd_control_send(&dev, blob, 128, 200);
    r = drain_ep0(&dev);
    EXPECT_EQ(r.packets, 3);
    EXPECT(r.zlp);
    EXPECT(memcmp(r.data, blob, 128) == 0);
    usbd_control_send(&dev, blob, 128, 70);
    r = drain_ep0(&dev);
    EXPECT_EQ(r.len, 70);
    EXPECT_EQ(r.packets, 2);
    EXPECT(!r.zlp);
}

static void test_address_and_configuration(void)
{
    static struct usbd dev;
    fresh(&dev);
    EXPECT(control(&dev, 0x00, 9, 1, 0, 0).stalled); /* SET_CONFIGURATION before an address */
    struct ctrl_result r = control(&dev, 0x00, 5, 42, 0, 0);
    EXPECT(r.acked);
    EXPECT_EQ(fake_address, 42);
    EXPECT(control(&dev, 0x00, 5, 128, 0, 0).stalled);

    r = control(&dev, 0x80, 8, 0, 0, 1);
    EXPECT_EQ(r.len, 1);
    EXPECT_EQ(r.data[0], 0);
    EXPECT(control(&dev, 0x00, 9, 2, 0, 0).stalled);
    EXPECT(control(&dev, 0x00, 9, 1, 0, 0).acked);
    EXPECT_EQ(config_on, 1);
    EXPECT(fake_out[1].open && fake_in[1].open);
    EXPECT(fake_out[1].busy); /* bulk OUT armed at once */
    EXPECT_EQ(fake_out[1].mps, FCP_USB_BULK_SIZE);
    r = control(&dev, 0x80, 8, 0, 0, 1);
    EXPECT_EQ(r.data[0], 1);
    EXPECT(control(&dev, 0x00, 5, 3, 0, 0).stalled); /* no SET_ADDRESS while configured */

    /* Interfaces: only alternate setting 0 exists. */
    r = control(&dev, 0x81, 10, 0, 1, 1);
    EXPECT_EQ(r.len, 1);
    EXPECT_EQ(r.data[0], 0);
    EXPECT(control(&dev, 0x01, 11, 0, 0, 0).acked);
    EXPECT(control(&dev, 0x01, 11, 1, 0, 0).stalled);
    EXPECT(control(&dev, 0x01, 11, 0, 2, 0).stalled);

    EXPECT(control(&dev, 0x00, 9, 0, 0, 0).acked);
    EXPECT_EQ(config_off, 1);
    EXPECT(!fake_out[1].open && !fake_in[1].open);
    EXPECT(control(&dev, 0x81, 10, 0, 0, 1).stalled); /* GET_INTERFACE needs a configuration */

    /* Host-to-device requests with a data stage are not supported: STALL, not a hang. */
    EXPECT(control(&dev, 0x00, 7, 0x0100, 0, 18).stalled);
    EXPECT(control(&dev, 0x80, 12, 0, 0x81, 2).stalled); /* SYNCH_FRAME */
}

static void test_status_and_halt(void)
{
    static struct usbd dev;
    fresh(&dev);
    enumerate(&dev);
    struct ctrl_result r = control(&dev, 0x80, 0, 0, 0, 2);
    EXPECT_EQ(r.len, 2);
    EXPECT_EQ(r.data[0], (fcp_usb_config_desc[7] & 0x40) ? 1 : 0);
    EXPECT_EQ(r.data[1], 0);
    r = control(&dev, 0x82, 0, 0, FCP_USB_EP_IN, 2);
    EXPECT_EQ(r.data[0], 0);
    EXPECT(control(&dev, 0x02, 3, 0, FCP_USB_EP_IN, 0).acked); /* SET_FEATURE(ENDPOINT_HALT) */
    EXPECT(fake_in[1].stalled);
    EXPECT_EQ(control(&dev, 0x82, 0, 0, FCP_USB_EP_IN, 2).data[0], 1);
    EXPECT(control(&dev, 0x02, 1, 0, FCP_USB_EP_IN, 0).acked); /* CLEAR_FEATURE */
    EXPECT(!fake_in[1].stalled);
    EXPECT_EQ(control(&dev, 0x82, 0, 0, FCP_USB_EP_IN, 2).data[0], 0);
    EXPECT(control(&dev, 0x82, 0, 0, 0x82, 2).stalled); /* no such endpoint */
    EXPECT(control(&dev, 0x02, 3, 0, 0x02, 0).stalled);
    EXPECT(control(&dev, 0x00, 3, 1, 0, 0).stalled); /* DEVICE_REMOTE_WAKEUP unsupported */
    EXPECT(control(&dev, 0x81, 0, 0, 2, 2).stalled); /* interface 2 does not exist */
    EXPECT_EQ(control(&dev, 0x81, 0, 0, 1, 2).len, 2);
    /* SET_INTERFACE returns the interface's endpoints to their defaults, halt included (USB 2.0 §9.1.1.5). */
    EXPECT(control(&dev, 0x02, 3, 0, FCP_USB_EP_OUT, 0).acked);
    EXPECT(control(&dev, 0x02, 3, 0, FCP_USB_EP_IN, 0).acked);
    EXPECT(control(&dev, 0x01, 11, 0, FCP_USB_IF_PROTOCOL, 0).acked);
    EXPECT(!fake_out[1].stalled && !fake_in[1].stalled);
}

static void test_dfu_runtime(void)
{
    static struct usbd dev;
    fresh(&dev);
    /* Before configuration the DFU interface does not exist. */
    EXPECT(control(&dev, 0xA1, FCP_DFU_REQ_GETSTATUS, 0, FCP_USB_IF_DFU, 6).stalled);
    enumerate(&dev);
    struct ctrl_result r = control(&dev, 0xA1, FCP_DFU_REQ_GETSTATUS, 0, FCP_USB_IF_DFU, 6);
    EXPECT(!r.stalled);
    EXPECT_EQ(r.len, 6);
    const uint8_t idle[6] = {0, 0, 0, 0, FCP_DFU_STATE_APP_IDLE, 0};
    EXPECT(memcmp(r.data, idle, 6) == 0);
    r = control(&dev, 0xA1, FCP_DFU_REQ_GETSTATE, 0, FCP_USB_IF_DFU, 1);
    EXPECT_EQ(r.len, 1);
    EXPECT_EQ(r.data[0], FCP_DFU_STATE_APP_IDLE);
    EXPECT(control(&dev, 0x21, 1, 0, FCP_USB_IF_DFU, 0).stalled);  /* DNLOAD in run-time mode */
    EXPECT(control(&dev, 0xA1, 2, 0, FCP_USB_IF_DFU, 64).stalled); /* UPLOAD */
    EXPECT(control(&dev, 0x21, FCP_DFU_REQ_DETACH, 1000, FCP_USB_IF_PROTOCOL, 0).stalled);

    /* DETACH: acknowledged first, the hand-over happens only after the status stage went out. */
    const uint8_t detach[8] = {0x21, FCP_DFU_REQ_DETACH, 0xE8, 0x03, FCP_USB_IF_DFU, 0, 0, 0};
    host_setup(&dev, detach);
    EXPECT(fake_in[0].busy && fake_in[0].len == 0);
    EXPECT_EQ(detach_calls, 0);
    r = drain_ep0(&dev);
    EXPECT(r.acked);
    EXPECT_EQ(detach_calls, 1);
    r = control(&dev, 0xA1, FCP_DFU_REQ_GETSTATE, 0, FCP_USB_IF_DFU, 1);
    EXPECT_EQ(r.data[0], FCP_DFU_STATE_APP_DETACH);
}

static void test_bus_reset(void)
{
    static struct usbd dev;
    fresh(&dev);
    enumerate(&dev);
    EXPECT_EQ(config_on, 1);
    usbd_on_bus_reset(&dev);
    EXPECT_EQ(config_off, 1);
    EXPECT_EQ(dev.configuration, 0);
    EXPECT_EQ(dev.address, 0);
    EXPECT(!fake_out[1].open);
    /* A reset while in appDETACH is the host's other way of asking for the bootloader (DFU 1.1 §5.1). */
    enumerate(&dev);
    EXPECT(control(&dev, 0x21, FCP_DFU_REQ_DETACH, 1000, FCP_USB_IF_DFU, 0).acked);
    EXPECT_EQ(detach_calls, 1);
    usbd_on_bus_reset(&dev);
    EXPECT_EQ(detach_calls, 2);
}

/* The safety channel: device-recipient vendor requests (no interface needed, so no claim on the host side). */
static void test_safety_channel(void)
{
    static struct usbd dev;
    fresh(&dev);
    struct ctrl_result r = control(&dev, FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, FCP_MSG_ESTOP, 0, 0);
    EXPECT(r.acked && !r.stalled);
    r = control(&dev, FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, FCP_MSG_STOP, 0, 0);
    EXPECT(r.acked);
    EXPECT(safety_calls == 2 && safety_ids[0] == FCP_MSG_ESTOP && safety_ids[1] == FCP_MSG_STOP);
    r = control(&dev, FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, FCP_MSG_MOVE, 0, 0); /* refused by the app */
    EXPECT(r.stalled);
    r = control(&dev, FCP_USB_RT_VENDOR_OUT, FCP_USB_REQ_SAFETY, 0x0107, 0, 0); /* not a message id */
    EXPECT(r.stalled);
    r = control(&dev, 0x41, FCP_USB_REQ_SAFETY, FCP_MSG_STOP, 0, 0); /* interface recipient */
    EXPECT(r.stalled);
    EXPECT_EQ(safety_calls, 3);
    r = control(&dev, FCP_USB_RT_VENDOR_IN, FCP_USB_REQ_STATUS, 0, 0, 64);
    EXPECT(!r.stalled);
    EXPECT_EQ(r.len, sizeof status_payload);
    EXPECT(memcmp(r.data, status_payload, sizeof status_payload) == 0);
    r = control(&dev, FCP_USB_RT_VENDOR_IN, FCP_USB_REQ_STATUS, 0, 0, 8); /* too short for the whole status */
    EXPECT(r.stalled);
    /* the safety channel works before SET_CONFIGURATION too: it does not depend on interface 0 */
    EXPECT_EQ(dev.configuration, 0);
}

int main(void)
{
    test_descriptors();
    test_msos20();
    test_zlp_rule();
    test_address_and_configuration();
    test_status_and_halt();
    test_dfu_runtime();
    test_bus_reset();
    test_safety_channel();
    TEST_DONE();
}
