/* USB identity of the filtercam controller: ids, interfaces, endpoints and the descriptor tables both the
 * firmware's USB stack and the simulator's emulated device serve byte for byte.
 * SPDX-License-Identifier: MIT */
#ifndef FCPROTO_USB_H
#define FCPROTO_USB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Ids: VID 0x1209 is the pid.codes open-source vendor id. PID 0x0001 is pid.codes' *test* PID, reserved for
 * private testing and shared with every other project testing on it: hosts must therefore also match the
 * product string and IDENTIFY before talking to a device. A real PID must be requested from pid.codes before
 * boards are distributed (see PROTOCOL.md "USB identity"). */
#define FCP_USB_VID        0x1209u
#define FCP_USB_PID        0x0001u
#define FCP_USB_BCD_DEVICE 0x0100u /**< device release 1.00 (bcd) */
#define FCP_USB_BCD_USB    0x0210u /**< USB 2.1: the host reads the BOS (needed for Microsoft OS 2.0) */
#define FCP_USB_EP0_SIZE   64u

/* Interface 0: vendor-specific protocol interface, one bulk OUT and one bulk IN endpoint, full speed. */
#define FCP_USB_IF_PROTOCOL 0u
#define FCP_USB_EP_OUT      0x01u
#define FCP_USB_EP_IN       0x81u
#define FCP_USB_BULK_SIZE   64u

/* Interface 1: DFU 1.1 run-time interface (class 0xFE, subclass 1, protocol 1) with no endpoints. */
#define FCP_USB_IF_DFU                1u
#define FCP_USB_DFU_ATTRIBUTES        0x0Bu /**< bitWillDetach | bitCanUpload | bitCanDnload */
#define FCP_USB_DFU_DETACH_TIMEOUT_MS 1000u
#define FCP_USB_DFU_TRANSFER_SIZE     2048u
#define FCP_USB_DFU_VERSION           0x0110u
/* DFU class requests (bmRequestType 0x21 / 0xA1, wIndex = FCP_USB_IF_DFU) a run-time interface handles. */
#define FCP_DFU_REQ_DETACH            0x00u
#define FCP_DFU_REQ_GETSTATUS         0x03u
#define FCP_DFU_REQ_GETSTATE          0x05u
#define FCP_DFU_STATE_APP_IDLE        0x00u
#define FCP_DFU_STATE_APP_DETACH      0x01u

/* Microsoft OS 2.0: BOS platform capability announces the descriptor set, fetched with a vendor request
 * (bmRequestType 0xC0, bRequest = FCP_USB_MS_VENDOR_CODE, wValue 0, wIndex = 7). WinUSB is bound to both
 * interfaces; interface 0 registers this DeviceInterfaceGUID. */
#define FCP_USB_MS_VENDOR_CODE            0x01u
#define FCP_USB_MS_OS_20_DESCRIPTOR_INDEX 0x0007u
#define FCP_USB_DEVICE_INTERFACE_GUID     "{6149691F-581A-4EDE-A532-9240086C4AD3}"

/* The safety channel (PROTOCOL.md 1.2): vendor requests to the *device* on EP0, which need no claim of interface 0,
 * so a second program can stop the gantry and read its status while another holds the protocol interface.
 *   bmRequestType 0x40, bRequest FCP_USB_REQ_SAFETY, wValue = FCP_MSG_STOP or FCP_MSG_ESTOP, wIndex 0, wLength 0:
 *     the request is executed as if it came over the protocol link; the status stage completes once it is queued.
 *   bmRequestType 0xC0, bRequest FCP_USB_REQ_STATUS, wValue 0, wIndex 0, wLength >= 36:
 *     the STATUS_RSP payload (section 4.2 layout) as of the device's last main-loop pass.
 * Anything else (another wValue, a data stage on the OUT request) is STALLed. */
#define FCP_USB_REQ_SAFETY    0x02u
#define FCP_USB_REQ_STATUS    0x03u
#define FCP_USB_RT_VENDOR_OUT 0x40u /* host-to-device, vendor, device recipient */
#define FCP_USB_RT_VENDOR_IN  0xC0u /* device-to-host, vendor, device recipient */

/* Strings (US English, langid 0x0409); index 3 is the serial number: 24 hex digits of the 96-bit unique id. */
#define FCP_USB_LANGID           0x0409u
#define FCP_USB_STR_MANUFACTURER "filtercam project"
#define FCP_USB_STR_PRODUCT      "filtercam gantry controller"
#define FCP_USB_STR_IF_PROTOCOL  "filtercam protocol"
#define FCP_USB_STR_IF_DFU       "filtercam DFU runtime"
enum {
    FCP_USB_STRI_LANGID = 0,
    FCP_USB_STRI_MANUFACTURER = 1,
    FCP_USB_STRI_PRODUCT = 2,
    FCP_USB_STRI_SERIAL = 3,
    FCP_USB_STRI_IF_PROTOCOL = 4,
    FCP_USB_STRI_IF_DFU = 5,
    FCP_USB_STRI_COUNT = 6
};

/* Descriptor types (USB 2.0 table 9-5, USB 3.x BOS). */
#define FCP_USB_DT_DEVICE            0x01u
#define FCP_USB_DT_CONFIGURATION     0x02u
#define FCP_USB_DT_STRING            0x03u
#define FCP_USB_DT_INTERFACE         0x04u
#define FCP_USB_DT_ENDPOINT          0x05u
#define FCP_USB_DT_DEVICE_QUALIFIER  0x06u /**< full-speed-only device: answered with STALL */
#define FCP_USB_DT_BOS               0x0Fu
#define FCP_USB_DT_DEVICE_CAPABILITY 0x10u
#define FCP_USB_DT_DFU_FUNCTIONAL    0x21u

/* Sizes of the tables below. */
#define FCP_USB_DEVICE_DESC_LEN 18u
#define FCP_USB_CONFIG_DESC_LEN 50u  /**< wTotalLength: config 9 + if0 9 + 2 x ep 7 + if1 9 + DFU functional 9 */
#define FCP_USB_BOS_DESC_LEN    40u  /**< BOS 5 + USB 2.0 extension 7 + MS OS 2.0 platform capability 28 */
#define FCP_USB_MSOS20_SET_LEN  206u /**< MS OS 2.0 descriptor set */
#define FCP_USB_SERIAL_DIGITS   24u
#define FCP_USB_SERIAL_DESC_LEN (2u + 2u * FCP_USB_SERIAL_DIGITS) /* 50 */

/** The descriptor tables (const, in flash on the firmware). */
extern const uint8_t fcp_usb_device_desc[FCP_USB_DEVICE_DESC_LEN];
extern const uint8_t fcp_usb_config_desc[FCP_USB_CONFIG_DESC_LEN];
extern const uint8_t fcp_usb_bos_desc[FCP_USB_BOS_DESC_LEN];
extern const uint8_t fcp_usb_msos20_set[FCP_USB_MSOS20_SET_LEN];

/** String descriptor `index` (0 = language ids, 1, 2, 4, 5); NULL for the serial (3) or an unknown index.
 *  *len = its length (bLength). */
const uint8_t *fcp_usb_string_desc(uint8_t index, uint16_t *len);

/** Build the serial-number string descriptor from the MCU's 96-bit unique id: 24 upper-case hex digits,
 *  uid[0] then uid[1] then uid[2], each most significant nibble first (e.g. uid[0] = 0x00360025 -> "00360025").
 *  out must hold FCP_USB_SERIAL_DESC_LEN bytes; returns the length written (0 if cap is too small). */
size_t fcp_usb_serial_desc(const uint32_t uid[3], uint8_t *out, size_t cap);

/** Answer GET_DESCRIPTOR(type, index) (wValue high/low byte): device, configuration, BOS or string; the serial
 *  comes from serial_desc (built once with fcp_usb_serial_desc). Returns false for anything else (STALL),
 *  including DEVICE_QUALIFIER. The caller sends min(*len, wLength) bytes. */
bool fcp_usb_get_descriptor(uint8_t type, uint8_t index, const uint8_t *serial_desc, const uint8_t **data,
                            uint16_t *len);

/** Answer a device-to-host vendor request: the MS OS 2.0 descriptor set for bRequest = FCP_USB_MS_VENDOR_CODE,
 *  wIndex = 7. Returns false for anything else (STALL). */
bool fcp_usb_vendor_request(uint8_t b_request, uint16_t w_index, const uint8_t **data, uint16_t *len);

#ifdef __cplusplus
}
#endif
#endif
