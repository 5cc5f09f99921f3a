/* USB on-the-go full-speed (OTG_FS) register map, device mode only (RM0383 §22.16). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_OTG_FS_H
#define FC_STM32_REGS_OTG_FS_H

#include <stddef.h>
#include <stdint.h>

/* Core global registers (§22.16.1 .. §22.16.3), base 0x50000000. */
typedef struct {
    volatile uint32_t GOTGCTL;  /* 0x000 */
    volatile uint32_t GOTGINT;  /* 0x004 */
    volatile uint32_t GAHBCFG;  /* 0x008 AHB configuration */
    volatile uint32_t GUSBCFG;  /* 0x00C USB configuration */
    volatile uint32_t GRSTCTL;  /* 0x010 reset */
    volatile uint32_t GINTSTS;  /* 0x014 core interrupt (rc_w1 bits) */
    volatile uint32_t GINTMSK;  /* 0x018 interrupt mask */
    volatile uint32_t GRXSTSR;  /* 0x01C receive status debug read */
    volatile uint32_t GRXSTSP;  /* 0x020 receive status read and pop */
    volatile uint32_t GRXFSIZ;  /* 0x024 receive FIFO size (words) */
    volatile uint32_t DIEPTXF0; /* 0x028 EP0 TX FIFO: start [15:0], depth [31:16] (words) */
    volatile uint32_t HNPTXSTS; /* 0x02C */
    uint32_t reserved0[2];
    volatile uint32_t GCCFG; /* 0x038 general core configuration */
    volatile uint32_t CID;   /* 0x03C */
    uint32_t reserved1[48];
    volatile uint32_t HPTXFSIZ;   /* 0x100 */
    volatile uint32_t DIEPTXF[3]; /* 0x104.. IN EP1..3 TX FIFO sizes */
} otg_global_t;

/* Device-mode registers (§22.16.4), base + 0x800. */
typedef struct {
    volatile uint32_t DCFG; /* 0x800 */
    volatile uint32_t DCTL; /* 0x804 */
    volatile uint32_t DSTS; /* 0x808 */
    uint32_t reserved0;
    volatile uint32_t DIEPMSK;  /* 0x810 */
    volatile uint32_t DOEPMSK;  /* 0x814 */
    volatile uint32_t DAINT;    /* 0x818 */
    volatile uint32_t DAINTMSK; /* 0x81C */
    uint32_t reserved1[2];
    volatile uint32_t DVBUSDIS;   /* 0x828 */
    volatile uint32_t DVBUSPULSE; /* 0x82C */
    uint32_t reserved2;
    volatile uint32_t DIEPEMPMSK; /* 0x834 IN EP FIFO-empty interrupt mask */
} otg_device_t;

/* One IN (base + 0x900 + 0x20 n) or OUT (base + 0xB00 + 0x20 n) endpoint. */
typedef struct {
    volatile uint32_t CTL; /* +0x00 DIEPCTLn / DOEPCTLn */
    uint32_t reserved0;
    volatile uint32_t INT; /* +0x08 DIEPINTn / DOEPINTn (rc_w1) */
    uint32_t reserved1;
    volatile uint32_t TSIZ; /* +0x10 DIEPTSIZn / DOEPTSIZn */
    uint32_t reserved2;
    volatile uint32_t TXFSTS; /* +0x18 DTXFSTSn (IN only): free words in the TX FIFO */
    uint32_t reserved3;
} otg_ep_t;

_Static_assert(offsetof(otg_global_t, GCCFG) == 0x038, "OTG_FS_GCCFG offset");
_Static_assert(offsetof(otg_global_t, DIEPTXF) == 0x104, "OTG_FS_DIEPTXF1 offset");
_Static_assert(offsetof(otg_device_t, DIEPEMPMSK) == 0x034, "OTG_FS_DIEPEMPMSK offset");
_Static_assert(sizeof(otg_ep_t) == 0x20, "endpoint register block stride");

#define OTG_FS_BASE  0x50000000u
#define OTG_GLOBAL   ((otg_global_t *)OTG_FS_BASE)
#define OTG_DEVICE   ((otg_device_t *)(OTG_FS_BASE + 0x800u))
#define OTG_INEP(n)  ((otg_ep_t *)(OTG_FS_BASE + 0x900u + 0x20u * (uint32_t)(n)))
#define OTG_OUTEP(n) ((otg_ep_t *)(OTG_FS_BASE + 0xB00u + 0x20u * (uint32_t)(n)))
#define OTG_PCGCCTL  (*(volatile uint32_t *)(OTG_FS_BASE + 0xE00u))
#define OTG_FIFO(n)  (*(volatile uint32_t *)(OTG_FS_BASE + 0x1000u * ((uint32_t)(n) + 1u)))

/* Dedicated FIFO RAM of the F411 OTG_FS: 1.25 KiB = 320 words (§22.11). */
#define OTG_FIFO_WORDS 320u
#define OTG_EP_COUNT   4u

#define OTG_GAHBCFG_GINTMSK (1u << 0)
#define OTG_GAHBCFG_TXFELVL (1u << 7) /* IN-EP FIFO-empty interrupt when completely empty */

#define OTG_GUSBCFG_PHYSEL    (1u << 6)
#define OTG_GUSBCFG_TRDT(x)   ((uint32_t)(x) << 10)
#define OTG_GUSBCFG_TRDT_MASK (0xFu << 10)
#define OTG_GUSBCFG_FDMOD     (1u << 30)

#define OTG_GRSTCTL_CSRST     (1u << 0)
#define OTG_GRSTCTL_RXFFLSH   (1u << 4)
#define OTG_GRSTCTL_TXFFLSH   (1u << 5)
#define OTG_GRSTCTL_TXFNUM(n) ((uint32_t)(n) << 6) /* 0x10 = all TX FIFOs */
#define OTG_GRSTCTL_AHBIDL    (1u << 31)

#define OTG_GINT_MMIS    (1u << 1)
#define OTG_GINT_OTGINT  (1u << 2)
#define OTG_GINT_SOF     (1u << 3)
#define OTG_GINT_RXFLVL  (1u << 4)
#define OTG_GINT_USBSUSP (1u << 11)
#define OTG_GINT_USBRST  (1u << 12)
#define OTG_GINT_ENUMDNE (1u << 13)
#define OTG_GINT_IEPINT  (1u << 18)
#define OTG_GINT_OEPINT  (1u << 19)
#define OTG_GINT_SRQINT  (1u << 30)
#define OTG_GINT_WKUPINT (1u << 31)

#define OTG_GRXSTS_EPNUM(x)   ((x) & 0xFu)
#define OTG_GRXSTS_BCNT(x)    (((x) >> 4) & 0x7FFu)
#define OTG_GRXSTS_PKTSTS(x)  (((x) >> 17) & 0xFu)
#define OTG_PKTSTS_OUT_NAK    1u
#define OTG_PKTSTS_OUT_DATA   2u
#define OTG_PKTSTS_OUT_DONE   3u
#define OTG_PKTSTS_SETUP_DONE 4u
#define OTG_PKTSTS_SETUP_DATA 6u

#define OTG_GCCFG_PWRDWN     (1u << 16) /* 1 = transceiver active */
#define OTG_GCCFG_VBUSBSEN   (1u << 19)
#define OTG_GCCFG_NOVBUSSENS (1u << 21) /* VBUS sensing off: B-session always valid */

#define OTG_DCFG_DSPD_FS  (3u << 0)
#define OTG_DCFG_NZLSOHSK (1u << 2)
#define OTG_DCFG_DAD(a)   ((uint32_t)(a) << 4)
#define OTG_DCFG_DAD_MASK (0x7Fu << 4)

#define OTG_DCTL_SDIS   (1u << 1) /* soft disconnect */
#define OTG_DCTL_CGINAK (1u << 8)
#define OTG_DCTL_CGONAK (1u << 10)

#define OTG_DEPINT_XFRC     (1u << 0) /* transfer completed (IN and OUT) */
#define OTG_DEPINT_EPDISD   (1u << 1)
#define OTG_DOEPINT_STUP    (1u << 3) /* SETUP phase done */
#define OTG_DOEPINT_OTEPDIS (1u << 4)
#define OTG_DOEPINT_B2BSTUP (1u << 6)
#define OTG_DIEPINT_TOC     (1u << 3)
#define OTG_DIEPINT_TXFE    (1u << 7)

#define OTG_DEPCTL_MPSIZ(x)   ((uint32_t)(x) & 0x7FFu)
#define OTG_DEPCTL_USBAEP     (1u << 15)
#define OTG_DEPCTL_NAKSTS     (1u << 17)
#define OTG_DEPCTL_EPTYP_BULK (2u << 18)
#define OTG_DEPCTL_STALL      (1u << 21)
#define OTG_DEPCTL_TXFNUM(n)  ((uint32_t)(n) << 22)
#define OTG_DEPCTL_CNAK       (1u << 26)
#define OTG_DEPCTL_SNAK       (1u << 27)
#define OTG_DEPCTL_SD0PID     (1u << 28)
#define OTG_DEPCTL_EPDIS      (1u << 30)
#define OTG_DEPCTL_EPENA      (1u << 31)
#define OTG_DEPCTL0_MPSIZ_64  (0u << 0) /* EP0 encodes its max packet: 00 = 64 bytes */

#define OTG_DEPTSIZ_XFRSIZ(x)    ((uint32_t)(x) & 0x7FFFFu)
#define OTG_DEPTSIZ_PKTCNT(x)    ((uint32_t)(x) << 19)
#define OTG_DOEPTSIZ0_STUPCNT(x) ((uint32_t)(x) << 29)

#endif
