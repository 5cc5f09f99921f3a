/* Host tests of the port's USB stack, vendor bulk interface: OUT bytes to the application with back-pressure,
   the IN queue packetised with zero-length packets, behaviour across configuration changes. */
/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fake_dcd.h"

static uint8_t got[4096];
static size_t got_len, accept_limit;

/* Takes at most accept_limit bytes per call (the core's receive buffer filling up). */
static size_t rx(void *ctx, const uint8_t *d, size_t n)
{
    (void)ctx;
    size_t take = n < accept_limit ? n : accept_limit;
    if (got_len + take <= sizeof got) {
        memcpy(got + got_len, d, take);
    }
    got_len += take;
    return take;
}

static void fresh(struct usbd *dev)
{
    static const uint32_t uid[3] = {1, 2, 3};
    const struct usbd_app app = {NULL, rx, NULL, NULL, NULL, NULL};
    got_len = 0;
    accept_limit = (size_t)-1;
    usbd_init(dev, uid, &app, &fake_dcd_ops, NULL);
    enumerate(dev);
}

static void test_out_backpressure(void)
{
    static struct usbd dev;
    uint8_t pkt[64];
    for (unsigned i = 0; i < sizeof pkt; i++) {
        pkt[i] = (uint8_t)(0xA0 + i);
    }
    fresh(&dev);
    EXPECT(host_bulk_out(&dev, pkt, 30));
    EXPECT_EQ(got_len, 30);
    EXPECT(memcmp(got, pkt, 30) == 0);
    EXPECT(fake_out[1].busy); /* re-armed: everything was taken */

    /* The application takes 10 of 64: the endpoint stays un-armed (the controller NAKs) ... */
    accept_limit = 10;
    EXPECT(host_bulk_out(&dev, pkt, 64));
    EXPECT_EQ(got_len, 40);
    EXPECT(!fake_out[1].busy);
    EXPECT(!host_bulk_out(&dev, pkt, 1));
    /* ... resume offers the rest in order, 10 at a time, and re-arms only when nothing is left. */
    for (int i = 0; i < 5; i++) {
        usbd_vendor_resume(&dev);
        EXPECT(!fake_out[1].busy);
    }
    usbd_vendor_resume(&dev);
    EXPECT_EQ(got_len, 30 + 64);
    EXPECT(memcmp(got + 30, pkt, 64) == 0);
    EXPECT(fake_out[1].busy);
    /* An application that takes more than offered cannot push the read position past the packet. */
    accept_limit = (size_t)-1;
    EXPECT(host_bulk_out(&dev, pkt, 0)); /* zero-length packet: nothing delivered, re-armed */
    EXPECT_EQ(got_len, 94);
    EXPECT(fake_out[1].busy);
}

static void test_in_packets(void)
{
    static struct usbd dev;
    static uint8_t msg[3000], back[3000];
    for (unsigned i = 0; i < sizeof msg; i++) {
        msg[i] = (uint8_t)(i * 7u + 1u);
    }
    fresh(&dev);
    uint8_t pkt[64];
    /* 100 bytes: a full and a short packet, no ZLP. */
    EXPECT_EQ(usbd_vendor_write(&dev, msg, 100), 100);
    EXPECT_EQ(host_bulk_in(&dev, pkt), 64);
    EXPECT(memcmp(pkt, msg, 64) == 0);
    EXPECT_EQ(host_bulk_in(&dev, pkt), 36);
    EXPECT(memcmp(pkt, msg + 64, 36) == 0);
    EXPECT_EQ(host_bulk_in(&dev, pkt), -1);
    /* Exactly 64 bytes: the host's read completes only with a ZLP behind the full packet. */
    EXPECT_EQ(usbd_vendor_write(&dev, msg, 64), 64);
    EXPECT_EQ(host_bulk_in(&dev, pkt), 64);
    EXPECT_EQ(host_bulk_in(&dev, pkt), 0);
    EXPECT_EQ(host_bulk_in(&dev, pkt), -1);
    /* More than the ring holds: accepted up to its size, delivered intact, the rest offered later. */
    size_t took = usbd_vendor_write(&dev, msg, sizeof msg);
    EXPECT_EQ(took, USBD_TX_RING);
    size_t n = 0;
    int k;
    while ((k = host_bulk_in(&dev, back + n)) > 0) {
        n += (size_t)k;
        if (took < sizeof msg) {
            took += usbd_vendor_write(&dev, msg + took, sizeof msg - took);
        }
    }
    EXPECT_EQ(n, sizeof msg);
    EXPECT(memcmp(back, msg, sizeof msg) == 0);
    EXPECT_EQ(k, (sizeof msg % 64) == 0 ? 0 : -1);
}

static void test_not_configured(void)
{
    static struct usbd dev;
    fresh(&dev);
    EXPECT(control(&dev, 0x00, 9, 0, 0, 0).acked);
    uint8_t b[4] = {1, 2, 3, 4};
    EXPECT_EQ(usbd_vendor_write(&dev, b, 4), 0);
    EXPECT(!fake_in[1].busy);
    /* Bytes queued before a reset are dropped with the configuration, not sent to the next host. */
    EXPECT(control(&dev, 0x00, 9, 1, 0, 0).acked);
    EXPECT(fake_in[1].open);
    fake_in[1].open = false; /* pretend the endpoint is busy elsewhere so the bytes stay queued */
    EXPECT_EQ(usbd_vendor_write(&dev, b, 4), 4);
    usbd_on_bus_reset(&dev);
    enumerate(&dev);
    uint8_t pkt[64];
    EXPECT_EQ(host_bulk_in(&dev, pkt), -1);
    EXPECT_EQ(usbd_vendor_write(&dev, b, 4), 4);
    EXPECT_EQ(host_bulk_in(&dev, pkt), 4);
}

int main(void)
{
    test_out_backpressure();
    test_in_packets();
    test_not_configured();
    TEST_DONE();
}
