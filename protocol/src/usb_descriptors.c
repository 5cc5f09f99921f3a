/* The USB descriptors of the filtercam controller as const byte tables (USB 2.0 ch. 9, DFU 1.1 sec. 4.1,
 * Microsoft OS 2.0 descriptors); served unchanged by the firmware and by the simulator's emulated device.
 * SPDX-License-Identifier: MIT */
#include "fcproto/usb.h"

#define LE16(v) (uint8_t)((v) & 0xFFu), (uint8_t)(((v) >> 8) & 0xFFu)

const uint8_t fcp_usb_device_desc[FCP_USB_DEVICE_DESC_LEN] = {
    18,
    FCP_USB_DT_DEVICE,
    LE16(FCP_USB_BCD_USB),
    0x00,
    0x00,
    0x00, /* class per interface */
    FCP_USB_EP0_SIZE,
    LE16(FCP_USB_VID),
    LE16(FCP_USB_PID),
    LE16(FCP_USB_BCD_DEVICE),
    FCP_USB_STRI_MANUFACTURER,
    FCP_USB_STRI_PRODUCT,
    FCP_USB_STRI_SERIAL,
    1, /* bNumConfigurations */
};

const uint8_t fcp_usb_config_desc[FCP_USB_CONFIG_DESC_LEN] = {
    /* configuration */
    9,
    FCP_USB_DT_CONFIGURATION,
    LE16(FCP_USB_CONFIG_DESC_LEN),
    2,    /* bNumInterfaces */
    1,    /* bConfigurationValue */
    0,    /* iConfiguration */
    0x80, /* bmAttributes: bus powered, no remote wakeup */
    50,   /* bMaxPower: 100 mA (2 mA units) */
    /* interface 0: vendor-specific protocol interface */
    9,
    FCP_USB_DT_INTERFACE,
    FCP_USB_IF_PROTOCOL,
    0,
    2,
    0xFF,
    0x00,
    0x00,
    FCP_USB_STRI_IF_PROTOCOL,
    7,
    FCP_USB_DT_ENDPOINT,
    FCP_USB_EP_OUT,
    0x02 /* bulk */,
    LE16(FCP_USB_BULK_SIZE),
    0,
    7,
    FCP_USB_DT_ENDPOINT,
    FCP_USB_EP_IN,
    0x02 /* bulk */,
    LE16(FCP_USB_BULK_SIZE),
    0,
    /* interface 1: DFU 1.1 run-time (application specific class 0xFE, subclass 1 DFU, protocol 1 run-time) */
    9,
    FCP_USB_DT_INTERFACE,
    FCP_USB_IF_DFU,
    0,
    0,
    0xFE,
    0x01,
    0x01,
    FCP_USB_STRI_IF_DFU,
    9,
    FCP_USB_DT_DFU_FUNCTIONAL,
    FCP_USB_DFU_ATTRIBUTES,
    LE16(FCP_USB_DFU_DETACH_TIMEOUT_MS),
    LE16(FCP_USB_DFU_TRANSFER_SIZE),
    LE16(FCP_USB_DFU_VERSION),
};

const uint8_t fcp_usb_bos_desc[FCP_USB_BOS_DESC_LEN] = {
    5,
    FCP_USB_DT_BOS,
    LE16(FCP_USB_BOS_DESC_LEN),
    2 /* bNumDeviceCaps */,
    /* USB 2.0 extension: no LPM (required by Windows for bcdUSB 2.1 devices) */
    7,
    FCP_USB_DT_DEVICE_CAPABILITY,
    0x02,
    0x00,
    0x00,
    0x00,
    0x00,
    /* platform capability: Microsoft OS 2.0, UUID {D8DD60DF-4589-4CC7-9CD2-659D9E648A9F} in wire order */
    28,
    FCP_USB_DT_DEVICE_CAPABILITY,
    0x05,
    0x00,
    0xDF,
    0x60,
    0xDD,
    0xD8,
    0x89,
    0x45,
    0xC7,
    0x4C,
    0x9C,
    0xD2,
    0x65,
    0x9D,
    0x9E,
    0x64,
    0x8A,
    0x9F,
    0x00,
    0x00,
    0x03,
    0x06, /* dwWindowsVersion 0x06030000: Windows 8.1 and later */
    LE16(FCP_USB_MSOS20_SET_LEN),
    FCP_USB_MS_VENDOR_CODE,
    0x00, /* bAltEnumCode: none */
};

/* Descriptor set: header 10, configuration subset 8, function 0 subset 8 + compatible id 20 + registry property
 * 132, function 1 subset 8 + compatible id 20 = 206 bytes. */
const uint8_t fcp_usb_msos20_set[FCP_USB_MSOS20_SET_LEN] = {
    LE16(10),
    LE16(0x0000) /* set header */,
    0x00,
    0x00,
    0x03,
    0x06,
    LE16(FCP_USB_MSOS20_SET_LEN),
    LE16(8),
    LE16(0x0001) /* configuration subset */,
    0 /* configuration index */,
    0,
    LE16(FCP_USB_MSOS20_SET_LEN - 10),
    /* function subset for interface 0: WinUSB and the DeviceInterfaceGUIDs registry value */
    LE16(8),
    LE16(0x0002),
    FCP_USB_IF_PROTOCOL,
    0,
    LE16(8 + 20 + 132),
    LE16(20),
    LE16(0x0003),
    'W',
    'I',
    'N',
    'U',
    'S',
    'B',
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    LE16(132),
    LE16(0x0004),
    LE16(0x0007) /* REG_MULTI_SZ */,
    LE16(42),
    'D',
    0,
    'e',
    0,
    'v',
    0,
    'i',
    0,
    'c',
    0,
    'e',
    0,
    'I',
    0,
    'n',
    0,
    't',
    0,
    'e',
    0,
    'r',
    0,
    'f',
    0,
    'a',
    0,
    'c',
    0,
    'e',
    0,
    'G',
    0,
    'U',
    0,
    'I',
    0,
    'D',
    0,
    's',
    0,
    0,
    0,
    LE16(80),
    '{',
    0,
    '6',
    0,
    '1',
    0,
    '4',
    0,
    '9',
    0,
    '6',
    0,
    '9',
    0,
    '1',
    0,
    'F',
    0,
    '-',
    0,
    '5',
    0,
    '8',
    0,
    '1',
    0,
    'A',
    0,
    '-',
    0,
    '4',
    0,
    'E',
    0,
    'D',
    0,
    'E',
    0,
    '-',
    0,
    'A',
    0,
    '5',
    0,
    '3',
    0,
    '2',
    0,
    '-',
    0,
    '9',
    0,
    '2',
    0,
    '4',
    0,
    '0',
    0,
    '0',
    0,
    '8',
    0,
    '6',
    0,
    'C',
    0,
    '4',
    0,
    'A',
    0,
    'D',
    0,
    '3',
    0,
    '}',
    0,
    0,
    0,
    0,
    0, /* function subset for interface 1 (DFU run-time): WinUSB, so libusb-based DFU tools can send DFU_DETACH */
    LE16(8),
    LE16(0x0002),
    FCP_USB_IF_DFU,
    0,
    LE16(8 + 20),
    LE16(20),
    LE16(0x0003),
    'W',
    'I',
    'N',
    'U',
    'S',
    'B',
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    0,
    0,
};

static const uint8_t k_str_langid[4] = {4, FCP_USB_DT_STRING, LE16(FCP_USB_LANGID)};

static const uint8_t k_str_manufacturer[36] = {
    36,  FCP_USB_DT_STRING,
    'f', 0,
    'i', 0,
    'l', 0,
    't', 0,
    'e', 0,
    'r', 0,
    'c', 0,
    'a', 0,
    'm', 0,
    ' ', 0,
    'p', 0,
    'r', 0,
    'o', 0,
    'j', 0,
    'e', 0,
    'c', 0,
    't', 0,
};

static const uint8_t k_str_product[56] = {
    56,  FCP_USB_DT_STRING,
    'f', 0,
    'i', 0,
    'l', 0,
    't', 0,
    'e', 0,
    'r', 0,
    'c', 0,
    'a', 0,
    'm', 0,
    ' ', 0,
    'g', 0,
    'a', 0,
    'n', 0,
    't', 0,
    'r', 0,
    'y', 0,
    ' ', 0,
    'c', 0,
    'o', 0,
    'n', 0,
    't', 0,
    'r', 0,
    'o', 0,
    'l', 0,
    'l', 0,
    'e', 0,
    'r', 0,
};

static const uint8_t k_str_if_protocol[38] = {
    38,  FCP_USB_DT_STRING,
    'f', 0,
    'i', 0,
    'l', 0,
    't', 0,
    'e', 0,
    'r', 0,
    'c', 0,
    'a', 0,
    'm', 0,
    ' ', 0,
    'p', 0,
    'r', 0,
    'o', 0,
    't', 0,
    'o', 0,
    'c', 0,
    'o', 0,
    'l', 0,
};

static const uint8_t k_str_if_dfu[44] = {
    44,  FCP_USB_DT_STRING,
    'f', 0,
    'i', 0,
    'l', 0,
    't', 0,
    'e', 0,
    'r', 0,
    'c', 0,
    'a', 0,
    'm', 0,
    ' ', 0,
    'D', 0,
    'F', 0,
    'U', 0,
    ' ', 0,
    'r', 0,
    'u', 0,
    'n', 0,
    't', 0,
    'i', 0,
    'm', 0,
    'e', 0,
};

#define STR(tab) {tab, (uint16_t)sizeof(tab)}
static const struct {
    const uint8_t *data;
    uint16_t len;
} k_strings[FCP_USB_STRI_COUNT] = {
    [FCP_USB_STRI_LANGID] = STR(k_str_langid),           [FCP_USB_STRI_MANUFACTURER] = STR(k_str_manufacturer),
    [FCP_USB_STRI_PRODUCT] = STR(k_str_product),         [FCP_USB_STRI_SERIAL] = {0, 0},
    [FCP_USB_STRI_IF_PROTOCOL] = STR(k_str_if_protocol), [FCP_USB_STRI_IF_DFU] = STR(k_str_if_dfu),
};

const uint8_t *fcp_usb_string_desc(uint8_t index, uint16_t *len)
{
    if (index >= FCP_USB_STRI_COUNT || k_strings[index].data == 0) {
        return 0;
    }
    *len = k_strings[index].len;
    return k_strings[index].data;
}

size_t fcp_usb_serial_desc(const uint32_t uid[3], uint8_t *out, size_t cap)
{
    static const char hex[] = "0123456789ABCDEF";
    if (cap < FCP_USB_SERIAL_DESC_LEN) {
        return 0;
    }
    out[0] = FCP_USB_SERIAL_DESC_LEN;
    out[1] = FCP_USB_DT_STRING;
    size_t o = 2;
    for (unsigned w = 0; w < 3; w++) {
        for (unsigned nib = 8; nib-- > 0;) {
            out[o++] = (uint8_t)hex[(uid[w] >> (4u * nib)) & 0xFu];
            out[o++] = 0;
        }
    }
    return o;
}

bool fcp_usb_get_descriptor(uint8_t type, uint8_t index, const uint8_t *serial_desc, const uint8_t **data,
                            uint16_t *len)
{
    switch (type) {
    case FCP_USB_DT_DEVICE:
        if (index != 0) {
            return false;
        }
        *data = fcp_usb_device_desc;
        *len = FCP_USB_DEVICE_DESC_LEN;
        return true;
    case FCP_USB_DT_CONFIGURATION:
        if (index != 0) {
            return false;
        }
        *data = fcp_usb_config_desc;
        *len = FCP_USB_CONFIG_DESC_LEN;
        return true;
    case FCP_USB_DT_BOS:
        if (index != 0) {
            return false;
        }
        *data = fcp_usb_bos_desc;
        *len = FCP_USB_BOS_DESC_LEN;
        return true;
    case FCP_USB_DT_STRING:
        if (index == FCP_USB_STRI_SERIAL) {
            if (serial_desc == 0) {
                return false;
            }
            *data = serial_desc;
            *len = serial_desc[0];
            return true;
        }
        *data = fcp_usb_string_desc(index, len);
        return *data != 0;
    default:
        return false; /* includes DEVICE_QUALIFIER: full-speed only */
    }
}

bool fcp_usb_vendor_request(uint8_t b_request, uint16_t w_index, const uint8_t **data, uint16_t *len)
{
    if (b_request != FCP_USB_MS_VENDOR_CODE || w_index != FCP_USB_MS_OS_20_DESCRIPTOR_INDEX) {
        return false;
    }
    *data = fcp_usb_msos20_set;
    *len = FCP_USB_MSOS20_SET_LEN;
    return true;
}
