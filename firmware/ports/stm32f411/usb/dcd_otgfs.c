/* OTG_FS device controller driver, slave (FIFO) mode, full speed, EP0 + bulk EP1 (RM0383 §22.17 programming model). */
/* SPDX-License-Identifier: MIT */
#include "dcd_otgfs.h"

#include <stddef.h>

#include "../gpio.h"
#include "../pins.h"
#include "../regs/nvic.h"
#include "../regs/otg_fs.h"
#include "../regs/rcc.h"
#include "../timer.h"
#include "../vectors.h"
#include "../wait.h"
#include "usb/usbd.h"

/* FIFO RAM split, in 32-bit words (total 320, RM0383 §22.11.3). RX: >= (5 x 1 control + 8) + (64/4 + 1) +
   2 x 2 OUT endpoints + 1 = 35 words; 128 gives room for back-to-back packets. TX0 holds one 64-byte packet
   (16 words) twice over, TX1 four bulk packets. */
#define FIFO_RX_WORDS  128u
#define FIFO_TX0_WORDS 32u
#define FIFO_TX1_WORDS 64u
_Static_assert(FIFO_RX_WORDS + FIFO_TX0_WORDS + FIFO_TX1_WORDS <= OTG_FIFO_WORDS, "FIFO RAM overcommitted");

/* TRDT = 6 for an AHB clock of 32 MHz or more (RM0383 §22.16.2, OTG_FS_GUSBCFG table). */
#define USB_TRDT         6u
#define DCD_POLLS        100000u
#define DCD_IRQ_PRIORITY 2u /* below the step timer (0) and the clock (1): hal.h priority rule 2 */

typedef struct {
    uint8_t *buf;
    uint16_t len;   /* requested (OUT: buffer size) */
    uint16_t count; /* OUT: bytes received so far */
    bool busy;
    bool open;
    uint16_t mps;
} dcd_ep_t;

static struct usbd *dcd_dev;
static dcd_ep_t ep_in[OTG_EP_COUNT], ep_out[OTG_EP_COUNT];
static uint32_t setup_words[2];

static void flush_fifos(void)
{
    otg_global_t *g = OTG_GLOBAL;
    g->GRSTCTL = OTG_GRSTCTL_TXFFLSH | OTG_GRSTCTL_TXFNUM(0x10u);
    (void)wait_bits(&g->GRSTCTL, OTG_GRSTCTL_TXFFLSH, 0u, DCD_POLLS);
    g->GRSTCTL = OTG_GRSTCTL_RXFFLSH;
    (void)wait_bits(&g->GRSTCTL, OTG_GRSTCTL_RXFFLSH, 0u, DCD_POLLS);
}

/* EP0 OUT always ready for up to three back-to-back SETUP packets (RM0383 §22.17.5 "Initialization on USB reset"). */
static void ep0_setup_arm(void)
{
    OTG_OUTEP(0)->TSIZ = OTG_DOEPTSIZ0_STUPCNT(3u) | OTG_DEPTSIZ_PKTCNT(1u) | OTG_DEPTSIZ_XFRSIZ(3u * 8u);
}

bool dcd_otgfs_init(struct usbd *dev)
{
    otg_global_t *g = OTG_GLOBAL;
    otg_device_t *d = OTG_DEVICE;
    dcd_dev = dev;

    RCC->AHB2ENR |= RCC_AHB2ENR_OTGFSEN;
    (void)RCC->AHB2ENR;
    gpio_setup((gpio_pin_t)PINS_USB_DM, GPIO_MODE_AF, GPIO_PULL_NONE, GPIO_SPEED_VERY_HIGH, PINS_USB_AF);
    gpio_setup((gpio_pin_t)PINS_USB_DP, GPIO_MODE_AF, GPIO_PULL_NONE, GPIO_SPEED_VERY_HIGH, PINS_USB_AF);

    /* Core soft reset once the AHB master is idle (RM0383 §22.17.1 core initialization). */
    if (!wait_bits(&g->GRSTCTL, OTG_GRSTCTL_AHBIDL, OTG_GRSTCTL_AHBIDL, DCD_POLLS)) {
        return false;
    }
    g->GRSTCTL |= OTG_GRSTCTL_CSRST;
    if (!wait_bits(&g->GRSTCTL, OTG_GRSTCTL_CSRST, 0u, DCD_POLLS) ||
        !wait_bits(&g->GRSTCTL, OTG_GRSTCTL_AHBIDL, OTG_GRSTCTL_AHBIDL, DCD_POLLS)) {
        return false;
    }
    /* Forced device mode takes effect after 25 ms (RM0383 §22.16.2 FDMOD). */
    g->GUSBCFG =
        (g->GUSBCFG & ~OTG_GUSBCFG_TRDT_MASK) | OTG_GUSBCFG_FDMOD | OTG_GUSBCFG_PHYSEL | OTG_GUSBCFG_TRDT(USB_TRDT);
    timer_delay_us(25000u);
    /* Transceiver on; the Black Pill does not wire VBUS to PA9, so VBUS sensing is off (B-session valid). */
    g->GCCFG = OTG_GCCFG_PWRDWN | OTG_GCCFG_NOVBUSSENS;
    OTG_PCGCCTL = 0u;
    d->DCTL |= OTG_DCTL_SDIS;
    d->DCFG = (d->DCFG & ~(OTG_DCFG_DAD_MASK | 3u)) | OTG_DCFG_DSPD_FS;

    g->GRXFSIZ = FIFO_RX_WORDS;
    g->DIEPTXF0 = (FIFO_TX0_WORDS << 16) | FIFO_RX_WORDS;
    g->DIEPTXF[0] = (FIFO_TX1_WORDS << 16) | (FIFO_RX_WORDS + FIFO_TX0_WORDS);
    flush_fifos();

    d->DIEPMSK = OTG_DEPINT_XFRC | OTG_DIEPINT_TOC;
    d->DOEPMSK = OTG_DEPINT_XFRC | OTG_DOEPINT_STUP;
    d->DAINTMSK = 0u;
    g->GINTSTS = 0xFFFFFFFFu;
    g->GINTMSK = OTG_GINT_USBRST | OTG_GINT_ENUMDNE | OTG_GINT_RXFLVL | OTG_GINT_IEPINT | OTG_GINT_OEPINT |
                 OTG_GINT_USBSUSP | OTG_GINT_WKUPINT;
    g->GAHBCFG = OTG_GAHBCFG_GINTMSK;
    nvic_enable(IRQ_OTG_FS, DCD_IRQ_PRIORITY);
    dcd_otgfs_connect(true);
    return true;
}

void dcd_otgfs_connect(bool on)
{
    if (on) {
        OTG_DEVICE->DCTL &= ~OTG_DCTL_SDIS;
    } else {
        OTG_DEVICE->DCTL |= OTG_DCTL_SDIS;
    }
}

static void set_address(void *ctx, uint8_t addr)
{
    (void)ctx;
    OTG_DEVICE->DCFG = (OTG_DEVICE->DCFG & ~OTG_DCFG_DAD_MASK) | OTG_DCFG_DAD(addr & 0x7Fu);
}

static void ep_open(void *ctx, uint8_t ep_addr, uint16_t mps)
{
    (void)ctx;
    uint8_t n = DCD_EP_NUM(ep_addr);
    if (n == 0u || n >= OTG_EP_COUNT) {
        return;
    }
    uint32_t ctl =
        OTG_DEPCTL_MPSIZ(mps) | OTG_DEPCTL_EPTYP_BULK | OTG_DEPCTL_SD0PID | OTG_DEPCTL_USBAEP | OTG_DEPCTL_SNAK;
    if (DCD_EP_IS_IN(ep_addr)) {
        OTG_INEP(n)->CTL = ctl | OTG_DEPCTL_TXFNUM(n);
        ep_in[n] = (dcd_ep_t){.open = true, .mps = mps};
        OTG_DEVICE->DAINTMSK |= 1u << n;
    } else {
        OTG_OUTEP(n)->CTL = ctl;
        ep_out[n] = (dcd_ep_t){.open = true, .mps = mps};
        OTG_DEVICE->DAINTMSK |= 1u << (16u + n);
    }
}

/* Disables an IN endpoint that may hold a transfer (RM0383 §22.17.6 "IN endpoint disable"). */
static void in_disable(uint8_t n)
{
    otg_ep_t *e = OTG_INEP(n);
    if (e->CTL & OTG_DEPCTL_EPENA) {
        e->CTL |= OTG_DEPCTL_SNAK | OTG_DEPCTL_EPDIS;
        (void)wait_bits(&e->INT, OTG_DEPINT_EPDISD, OTG_DEPINT_EPDISD, DCD_POLLS);
    }
    e->INT = 0xFFu;
    e->CTL = 0u;
    OTG_GLOBAL->GRSTCTL = OTG_GRSTCTL_TXFFLSH | OTG_GRSTCTL_TXFNUM(n);
    (void)wait_bits(&OTG_GLOBAL->GRSTCTL, OTG_GRSTCTL_TXFFLSH, 0u, DCD_POLLS);
}

/* Disables an OUT endpoint under global OUT NAK (RM0383 §22.17.6 "OUT endpoint disable"). */
static void out_disable(uint8_t n)
{
    otg_ep_t *e = OTG_OUTEP(n);
    if (e->CTL & OTG_DEPCTL_EPENA) {
        OTG_DEVICE->DCTL |= (1u << 9);                                      /* SGONAK */
        (void)wait_bits(&OTG_GLOBAL->GINTSTS, 1u << 7, 1u << 7, DCD_POLLS); /* GONAKEFF */
        e->CTL |= OTG_DEPCTL_EPDIS | OTG_DEPCTL_SNAK;
        (void)wait_bits(&e->INT, OTG_DEPINT_EPDISD, OTG_DEPINT_EPDISD, DCD_POLLS);
        OTG_DEVICE->DCTL |= OTG_DCTL_CGONAK;
    }
    e->INT = 0xFFu;
    e->CTL = 0u;
}

static void ep_close_all(void *ctx)
{
    (void)ctx;
    for (uint8_t n = 1u; n < OTG_EP_COUNT; n++) {
        in_disable(n);
        out_disable(n);
        ep_in[n] = (dcd_ep_t){0};
        ep_out[n] = (dcd_ep_t){0};
    }
    OTG_DEVICE->DAINTMSK = (1u << 0) | (1u << 16);
}

/* Copies len bytes into the TX FIFO of endpoint n, one 32-bit word at a time (RM0383 §22.17.6 "IN data"). */
static void fifo_write(uint8_t n, const uint8_t *src, uint16_t len)
{
    volatile uint32_t *fifo = &OTG_FIFO(n);
    for (uint16_t i = 0; i < len; i += 4u) {
        uint32_t w = 0u;
        for (uint16_t k = 0; k < 4u && i + k < len; k++) {
            w |= (uint32_t)src[i + k] << (8u * k);
        }
        *fifo = w;
    }
}

/* Reads len bytes from the RX FIFO; bytes beyond cap are popped and dropped. */
static void fifo_read(uint8_t *dst, uint16_t cap, uint16_t len)
{
    volatile uint32_t *fifo = &OTG_FIFO(0);
    for (uint16_t i = 0; i < len; i += 4u) {
        uint32_t w = *fifo;
        for (uint16_t k = 0; k < 4u && i + k < len; k++) {
            if (dst != NULL && i + k < cap) {
                dst[i + k] = (uint8_t)(w >> (8u * k));
            }
        }
    }
}

static bool ep_xfer(void *ctx, uint8_t ep_addr, uint8_t *buf, uint16_t len)
{
    (void)ctx;
    uint8_t n = DCD_EP_NUM(ep_addr);
    if (n >= OTG_EP_COUNT) {
        return false;
    }
    if (DCD_EP_IS_IN(ep_addr)) {
        dcd_ep_t *e = &ep_in[n];
        uint16_t mps = n == 0u ? FCP_USB_EP0_SIZE : e->mps;
        if (e->busy || (n != 0u && !e->open) || len > mps || OTG_INEP(n)->TXFSTS < (uint32_t)((len + 3u) / 4u)) {
            return false;
        }
        e->busy = true;
        e->len = len;
        OTG_INEP(n)->TSIZ = OTG_DEPTSIZ_PKTCNT(1u) | OTG_DEPTSIZ_XFRSIZ(len);
        OTG_INEP(n)->CTL |= OTG_DEPCTL_EPENA | OTG_DEPCTL_CNAK;
        fifo_write(n, buf, len);
        return true;
    }
    dcd_ep_t *e = &ep_out[n];
    if (e->busy || (n != 0u && !e->open)) {
        return false;
    }
    uint16_t mps = n == 0u ? FCP_USB_EP0_SIZE : e->mps;
    e->busy = true;
    e->buf = buf;
    e->len = len;
    e->count = 0u;
    /* OUT sizes are whole packets; a short packet ends the transfer early. */
    OTG_OUTEP(n)->TSIZ = (n == 0u ? OTG_DOEPTSIZ0_STUPCNT(3u) : 0u) | OTG_DEPTSIZ_PKTCNT(1u) | OTG_DEPTSIZ_XFRSIZ(mps);
    OTG_OUTEP(n)->CTL |= OTG_DEPCTL_EPENA | OTG_DEPCTL_CNAK;
    return true;
}

static void ep_stall(void *ctx, uint8_t ep_addr, bool stall)
{
    (void)ctx;
    uint8_t n = DCD_EP_NUM(ep_addr);
    if (n >= OTG_EP_COUNT) {
        return;
    }
    otg_ep_t *e = DCD_EP_IS_IN(ep_addr) ? OTG_INEP(n) : OTG_OUTEP(n);
    if (stall) {
        uint32_t dis = (DCD_EP_IS_IN(ep_addr) && (e->CTL & OTG_DEPCTL_EPENA)) ? OTG_DEPCTL_EPDIS : 0u;
        e->CTL |= OTG_DEPCTL_STALL | dis;
        if (DCD_EP_IS_IN(ep_addr)) {
            ep_in[n].busy = false;
        }
    } else {
        e->CTL = (e->CTL & ~OTG_DEPCTL_STALL) | (n != 0u ? OTG_DEPCTL_SD0PID : 0u);
    }
}

static bool ep_stalled(void *ctx, uint8_t ep_addr)
{
    (void)ctx;
    uint8_t n = DCD_EP_NUM(ep_addr);
    if (n >= OTG_EP_COUNT) {
        return false;
    }
    const otg_ep_t *e = DCD_EP_IS_IN(ep_addr) ? OTG_INEP(n) : OTG_OUTEP(n);
    return (e->CTL & OTG_DEPCTL_STALL) != 0u;
}

static void bus_reset(void)
{
    OTG_DEVICE->DCTL &= ~1u; /* RWUSIG */
    flush_fifos();
    for (uint8_t n = 0; n < OTG_EP_COUNT; n++) {
        OTG_OUTEP(n)->CTL |= OTG_DEPCTL_SNAK;
        OTG_INEP(n)->INT = 0xFFu;
        OTG_OUTEP(n)->INT = 0xFFu;
    }
    OTG_DEVICE->DAINTMSK = (1u << 0) | (1u << 16);
    set_address(NULL, 0u);
    ep_in[0] = (dcd_ep_t){0};
    ep_out[0] = (dcd_ep_t){0};
    ep0_setup_arm();
    usbd_on_bus_reset(dcd_dev);
}

/* Pops one RX FIFO entry (RM0383 §22.17.6 "packet read"). */
static void rx_pop(void)
{
    uint32_t st = OTG_GLOBAL->GRXSTSP;
    uint8_t n = (uint8_t)OTG_GRXSTS_EPNUM(st);
    uint16_t bcnt = (uint16_t)OTG_GRXSTS_BCNT(st);
    switch (OTG_GRXSTS_PKTSTS(st)) {
    case OTG_PKTSTS_SETUP_DATA:
        fifo_read((uint8_t *)setup_words, sizeof setup_words, bcnt);
        break;
    case OTG_PKTSTS_OUT_DATA: {
        dcd_ep_t *e = n < OTG_EP_COUNT ? &ep_out[n] : NULL;
        uint16_t room = (e != NULL && e->busy && e->count < e->len) ? (uint16_t)(e->len - e->count) : 0u;
        fifo_read(room ? e->buf + e->count : NULL, room, bcnt);
        if (e != NULL && room) {
            e->count = (uint16_t)(e->count + (bcnt < room ? bcnt : room));
        }
        break;
    }
    default: /* SETUP done, OUT done, global OUT NAK: the endpoint interrupt follows */
        break;
    }
}

static void out_ep_irq(void)
{
    uint32_t bits = (OTG_DEVICE->DAINT & OTG_DEVICE->DAINTMSK) >> 16;
    for (uint8_t n = 0; n < OTG_EP_COUNT; n++) {
        if ((bits & (1u << n)) == 0u) {
            continue;
        }
        uint32_t i = OTG_OUTEP(n)->INT;
        OTG_OUTEP(n)->INT = i;
        /* Completion before SETUP: a status OUT that ended just as the next request arrived. */
        if (i & OTG_DEPINT_XFRC) {
            ep_out[n].busy = false;
            if (n == 0u) {
                ep0_setup_arm();
            }
            usbd_on_xfer_done(dcd_dev, n, ep_out[n].count);
        }
        if (n == 0u && (i & OTG_DOEPINT_STUP)) {
            ep_out[0].busy = false;
            ep_in[0].busy = false;
            ep0_setup_arm();
            usbd_on_setup(dcd_dev, (const uint8_t *)setup_words);
        }
    }
}

static void in_ep_irq(void)
{
    uint32_t bits = OTG_DEVICE->DAINT & OTG_DEVICE->DAINTMSK & 0xFFFFu;
    for (uint8_t n = 0; n < OTG_EP_COUNT; n++) {
        if ((bits & (1u << n)) == 0u) {
            continue;
        }
        uint32_t i = OTG_INEP(n)->INT;
        OTG_INEP(n)->INT = i;
        if (i & OTG_DEPINT_XFRC) {
            ep_in[n].busy = false;
            usbd_on_xfer_done(dcd_dev, (uint8_t)(DCD_EP_IN | n), ep_in[n].len);
        }
    }
}

void otg_fs_irq_handler(void)
{
    otg_global_t *g = OTG_GLOBAL;
    uint32_t sts = g->GINTSTS & g->GINTMSK;
    if (sts & OTG_GINT_USBRST) {
        g->GINTSTS = OTG_GINT_USBRST;
        bus_reset();
    }
    if (sts & OTG_GINT_ENUMDNE) {
        g->GINTSTS = OTG_GINT_ENUMDNE;
        /* Full speed enumerated: EP0 max packet 64, clear the global IN NAK (RM0383 §22.17.5). */
        OTG_INEP(0)->CTL = (OTG_INEP(0)->CTL & ~3u) | OTG_DEPCTL0_MPSIZ_64;
        OTG_DEVICE->DCTL |= OTG_DCTL_CGINAK;
    }
    if (sts & (OTG_GINT_USBSUSP | OTG_GINT_WKUPINT)) {
        g->GINTSTS = sts & (OTG_GINT_USBSUSP | OTG_GINT_WKUPINT);
    }
    if (sts & OTG_GINT_RXFLVL) {
        g->GINTMSK &= ~OTG_GINT_RXFLVL;
        for (unsigned guard = 0; guard < 64u && (g->GINTSTS & OTG_GINT_RXFLVL); guard++) {
            rx_pop();
        }
        g->GINTMSK |= OTG_GINT_RXFLVL;
    }
    if (sts & OTG_GINT_OEPINT) {
        out_ep_irq();
    }
    if (sts & OTG_GINT_IEPINT) {
        in_ep_irq();
    }
}

static void connect(void *ctx, bool on)
{
    (void)ctx;
    dcd_otgfs_connect(on);
}

const struct dcd_ops dcd_otgfs_ops = {
    .connect = connect,
    .set_address = set_address,
    .ep_open = ep_open,
    .ep_close_all = ep_close_all,
    .ep_xfer = ep_xfer,
    .ep_stall = ep_stall,
    .ep_stalled = ep_stalled,
    .lock = dcd_otgfs_lock,
    .unlock = dcd_otgfs_unlock,
};
