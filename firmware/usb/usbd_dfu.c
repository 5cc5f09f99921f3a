/* DFU 1.1 run-time interface (DFU 1.1 §5.1, §6.1.2, §6.1.5): DETACH hands over to the ROM bootloader,
   GETSTATUS and GETSTATE report appIDLE / appDETACH; every other DFU request is refused in run-time mode. */
/* SPDX-License-Identifier: MIT */
#include "usbd.h"

#define DFU_STATUS_OK 0x00u
#define RT_DIR_IN     0x80u

void usbd_dfu_request(struct usbd *dev, const uint8_t s[8])
{
    bool in = (s[0] & RT_DIR_IN) != 0u;
    uint16_t length = (uint16_t)(s[6] | (s[7] << 8));

    switch (s[1]) {
    case FCP_DFU_REQ_DETACH:
        /* wValue = wDetachTimeout; with bitWillDetach set the device leaves by itself once the status
           stage is done, so the timeout needs no timer here. */
        if (in) {
            break;
        }
        dev->dfu_state = FCP_DFU_STATE_APP_DETACH;
        usbd_control_ack(dev);
        dev->after_status = USBD_AFTER_DFU_DETACH;
        return;
    case FCP_DFU_REQ_GETSTATUS: {
        if (!in || length == 0u) {
            break;
        }
        /* bStatus, bwPollTimeout (3 bytes, ms), bState, iString (DFU 1.1 §6.1.2) */
        const uint8_t st[6] = {DFU_STATUS_OK, 0u, 0u, 0u, dev->dfu_state, 0u};
        for (unsigned i = 0; i < sizeof st; i++) {
            dev->ep0_buf[i] = st[i];
        }
        usbd_control_send(dev, dev->ep0_buf, sizeof st, length);
        return;
    }
    case FCP_DFU_REQ_GETSTATE:
        if (!in || length == 0u) {
            break;
        }
        dev->ep0_buf[0] = dev->dfu_state;
        usbd_control_send(dev, dev->ep0_buf, 1u, length);
        return;
    default: /* DNLOAD, UPLOAD, CLRSTATUS, ABORT: only meaningful in DFU mode */
        break;
    }
    usbd_control_stall(dev);
}
