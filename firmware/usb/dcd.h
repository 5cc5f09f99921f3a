/* Device controller driver interface: what the USB stack (usbd_*) needs from a controller. Implemented by the
   STM32 OTG_FS driver (ports/stm32f411/usb/dcd_otgfs.c), the simulator's in-process host (sim/src/sim_dcd.c),
   Linux raw_gadget (sim/gadget/dcd_raw_gadget.c) and the tests' fake (tests/firmware_port/fake_dcd.c). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_USB_DCD_H
#define FC_USB_DCD_H

#include <stdbool.h>
#include <stdint.h>

struct usbd;

/* Endpoint addresses follow USB 2.0 §9.6.6: bit 7 = IN, bits 3..0 = number. */
#define DCD_EP_IN          0x80u
#define DCD_EP_NUM(addr)   ((uint8_t)((addr) & 0x0Fu))
#define DCD_EP_IS_IN(addr) (((addr) & DCD_EP_IN) != 0u)

/* A controller's operations; every one gets the controller's ctx. Events go the other way, from the controller
   to the usbd_on_* functions of usb/usbd.h, in the controller's interrupt context. */
struct dcd_ops {
    /* Connect to the bus (D+ pull-up on: the host sees the device and enumerates it) or leave it. Called by the
       firmware's main code (power-up, before a reset or bootloader jump), never by the stack itself. */
    void (*connect)(void *ctx, bool on);
    /* Apply the device address of a SET_ADDRESS request. Called when the SETUP arrives, before the status stage
       (the OTG core answers the status stage at the old address by itself, RM0383 §22.17.5). NULL: the
       controller handles SET_ADDRESS itself and never passes it on (dummy_hcd, many UDCs); the device counts as
       addressed from its first request. */
    void (*set_address)(void *ctx, uint8_t addr);
    /* Configure and activate a bulk endpoint with max packet size mps; its data toggle starts at DATA0. */
    void (*ep_open)(void *ctx, uint8_t ep_addr, uint16_t mps);
    /* Deactivate every endpoint except EP0 and drop their pending transfers (SET_CONFIGURATION 0, bus reset). */
    void (*ep_close_all)(void *ctx);
    /* Start one transfer of at most one max-size packet on ep_addr: for IN, send len bytes from buf (len 0 = a
       zero-length packet); for OUT, receive at most len bytes into buf. Completion is reported through
       usbd_on_xfer_done(), never from inside this call. buf must stay valid until then. Returns false if the
       endpoint is busy or closed. */
    bool (*ep_xfer)(void *ctx, uint8_t ep_addr, uint8_t *buf, uint16_t len);
    /* Halt (STALL) or un-halt an endpoint; un-halting resets its data toggle to DATA0 (USB 2.0 §9.4.5).
       On EP0 (either direction) the stall ends by itself at the next SETUP. */
    void (*ep_stall)(void *ctx, uint8_t ep_addr, bool stall);
    /* True while ep_addr is halted. */
    bool (*ep_stalled)(void *ctx, uint8_t ep_addr);
    /* Critical section around the main-loop side of the bulk queues: no controller event runs inside it
       (on the STM32 the OTG_FS interrupt is masked; a threaded controller takes its mutex). */
    uint32_t (*lock)(void *ctx);
    void (*unlock)(void *ctx, uint32_t state);
};

/* lock / unlock for a controller whose events never run while the main loop is inside the stack (they are
   delivered between main-loop steps, or under a lock the caller already holds). */
uint32_t dcd_lock_none(void *ctx);
void dcd_unlock_none(void *ctx, uint32_t state);

#endif
