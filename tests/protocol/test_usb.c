/* USB descriptors parsed back field by field (USB 2.0 ch. 9, DFU 1.1 4.1.3, Microsoft OS 2.0 descriptors).
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fcproto/usb.h"

static unsigned le16(const uint8_t *p)
{
    return (unsigned)p[0] | ((unsigned)p[1] << 8);
}

/* Compare a UTF-16LE string of n bytes with an ASCII string. */
static int utf16_eq(const uint8_t *p, size_t n, const char *ascii)
{
    if (n != 2 * strlen(ascii)) {
        return 0;
    }
    for (size_t i = 0; i < n / 2; i++) {
        if (p[2 * i] != (uint8_t)ascii[i] || p[2 * i + 1] != 0) {
            return 0;
        }
    }
    return 1;
}

static void test_device(void)
{
    const uint8_t *d = fcp_usb_device_desc;
    EXPECT_EQ(d[0], 18);
    EXPECT_EQ(d[1], 1);
    EXPECT_EQ(le16(d + 2), 0x0210);
    EXPECT_EQ(d[7], 64);
    EXPECT_EQ(le16(d + 8), 0x1209);
    EXPECT_EQ(le16(d + 10), FCP_USB_PID);
    EXPECT_EQ(d[14], FCP_USB_STRI_MANUFACTURER);
    EXPECT_EQ(d[15], FCP_USB_STRI_PRODUCT);
    EXPECT_EQ(d[16], FCP_USB_STRI_SERIAL);
    EXPECT_EQ(d[17], 1);
}

static void test_configuration(void)
{
    const uint8_t *c = fcp_usb_config_desc;
    EXPECT_EQ(c[1], 2);
    EXPECT_EQ(le16(c + 2), sizeof fcp_usb_config_desc);
    size_t off = 0, interfaces = 0, endpoints_expected = 0, endpoints_seen = 0, dfu_functional = 0;
    int cur_if = -1;
    while (off < sizeof fcp_usb_config_desc) {
        const uint8_t *p = c + off;
        EXPECT(p[0] >= 2 && off + p[0] <= sizeof fcp_usb_config_desc);
        if (p[0] < 2) {
            break;
        }
        switch (p[1]) {
        case 2:
            EXPECT_EQ(off, 0);
            EXPECT_EQ(p[0], 9);
            break;
        case 4:
            EXPECT_EQ(p[0], 9);
            EXPECT_EQ(endpoints_seen, endpoints_expected);
            cur_if = p[2];
            EXPECT_EQ(cur_if, (int)interfaces);
            interfaces++;
            endpoints_expected += p[4];
            if (cur_if == 0) {
                EXPECT_EQ(p[5], 0xFF);
                EXPECT_EQ(p[4], 2);
                EXPECT_EQ(p[8], FCP_USB_STRI_IF_PROTOCOL);
            } else {
                EXPECT(p[5] == 0xFE && p[6] == 0x01 && p[7] == 0x01);
                EXPECT_EQ(p[4], 0);
            }
            break;
        case 5:
            EXPECT_EQ(p[0], 7);
            EXPECT_EQ(cur_if, 0);
            EXPECT(p[2] == FCP_USB_EP_OUT || p[2] == FCP_USB_EP_IN);
            EXPECT_EQ(p[3], 0x02);
            EXPECT_EQ(le16(p + 4), 64);
            endpoints_seen++;
            break;
        case 0x21:
            EXPECT_EQ(p[0], 9);
            EXPECT_EQ(cur_if, 1);
            EXPECT(p[2] & 0x08); /* bitWillDetach */
            EXPECT_EQ(le16(p + 3), FCP_USB_DFU_DETACH_TIMEOUT_MS);
            EXPECT_EQ(le16(p + 5), FCP_USB_DFU_TRANSFER_SIZE);
            EXPECT_EQ(le16(p + 7), 0x0110);
            dfu_functional++;
            break;
        default:
            EXPECT(0);
        }
        off += p[0];
    }
    EXPECT_EQ(off, le16(c + 2));
    EXPECT_EQ(interfaces, c[4]);
    EXPECT_EQ(endpoints_seen, endpoints_expected);
    EXPECT_EQ(dfu_functional, 1);
}

static void test_bos_and_msos(void)
{
    static const uint8_t uuid[16] = {0xDF, 0x60, 0xDD, 0xD8, 0x89, 0x45, 0xC7, 0x4C,
                                     0x9C, 0xD2, 0x65, 0x9D, 0x9E, 0x64, 0x8A, 0x9F};
    const uint8_t *b = fcp_usb_bos_desc;
    EXPECT(b[0] == 5 && b[1] == 0x0F);
    EXPECT_EQ(le16(b + 2), sizeof fcp_usb_bos_desc);
    size_t off = 5, caps = 0;
    unsigned set_len = 0, vendor = 0;
    while (off < sizeof fcp_usb_bos_desc) {
        const uint8_t *p = b + off;
        EXPECT_EQ(p[1], 0x10);
        if (p[2] == 0x05) {
            EXPECT_EQ(p[0], 28);
            EXPECT(memcmp(p + 4, uuid, 16) == 0);
            EXPECT_EQ(le16(p + 22), 0x0603); /* high word of dwWindowsVersion 0x06030000 */
            set_len = le16(p + 24);
            vendor = p[26];
        } else {
            EXPECT(p[2] == 0x02 && p[0] == 7);
        }
        caps++;
        off += p[0];
    }
    EXPECT_EQ(off, sizeof fcp_usb_bos_desc);
    EXPECT_EQ(caps, b[4]);
    EXPECT_EQ(set_len, sizeof fcp_usb_msos20_set);
    EXPECT_EQ(vendor, FCP_USB_MS_VENDOR_CODE);

    const uint8_t *s = fcp_usb_msos20_set;
    EXPECT(le16(s) == 10 && le16(s + 2) == 0 && le16(s + 8) == sizeof fcp_usb_msos20_set);
    EXPECT(le16(s + 10) == 8 && le16(s + 12) == 1 && s[14] == 0);
    EXPECT_EQ(le16(s + 16), sizeof fcp_usb_msos20_set - 10);
    off = 18;
    unsigned functions = 0, guids = 0;
    while (off < sizeof fcp_usb_msos20_set) {
        EXPECT_EQ(le16(s + off + 2), 2); /* function subset header */
        unsigned iface = s[off + 4], sub_end = (unsigned)off + le16(s + off + 6);
        EXPECT(sub_end <= sizeof fcp_usb_msos20_set);
        EXPECT_EQ(iface, functions);
        off += 8;
        while (off < sub_end) {
            const uint8_t *p = s + off;
            unsigned len = le16(p), type = le16(p + 2);
            if (type == 3) {
                EXPECT_EQ(len, 20);
                EXPECT(memcmp(p + 4, "WINUSB\0\0", 8) == 0);
            } else {
                EXPECT_EQ(type, 4);
                EXPECT_EQ(le16(p + 4), 7); /* REG_MULTI_SZ */
                unsigned nlen = le16(p + 6), dlen = le16(p + 8 + nlen);
                EXPECT_EQ(len, 10 + nlen + dlen);
                EXPECT(utf16_eq(p + 8, nlen - 2, "DeviceInterfaceGUIDs"));
                EXPECT(utf16_eq(p + 10 + nlen, dlen - 4, FCP_USB_DEVICE_INTERFACE_GUID));
                EXPECT(memcmp(p + 10 + nlen + dlen - 4, "\0\0\0\0", 4) == 0);
                guids++;
            }
            off += len;
        }
        EXPECT_EQ(off, sub_end);
        functions++;
    }
    EXPECT_EQ(functions, 2);
    EXPECT_EQ(guids, 1);
}

static void test_strings(void)
{
    static const struct {
        uint8_t index;
        const char *text;
    } want[] = {{FCP_USB_STRI_MANUFACTURER, FCP_USB_STR_MANUFACTURER},
                {FCP_USB_STRI_PRODUCT, FCP_USB_STR_PRODUCT},
                {FCP_USB_STRI_IF_PROTOCOL, FCP_USB_STR_IF_PROTOCOL},
                {FCP_USB_STRI_IF_DFU, FCP_USB_STR_IF_DFU}};
    uint16_t len = 0;
    const uint8_t *p = fcp_usb_string_desc(0, &len);
    EXPECT(p && len == 4 && p[0] == 4 && p[1] == 3 && le16(p + 2) == 0x0409);
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        p = fcp_usb_string_desc(want[i].index, &len);
        EXPECT(p && p[0] == len && p[1] == 3 && utf16_eq(p + 2, len - 2u, want[i].text));
    }
    EXPECT(fcp_usb_string_desc(FCP_USB_STRI_SERIAL, &len) == NULL);
    EXPECT(fcp_usb_string_desc(FCP_USB_STRI_COUNT, &len) == NULL);

    const uint32_t uid[3] = {0x00360025u, 0x3133470Fu, 0x36383730u};
    uint8_t ser[FCP_USB_SERIAL_DESC_LEN];
    EXPECT_EQ(fcp_usb_serial_desc(uid, ser, sizeof ser - 1), 0);
    EXPECT_EQ(fcp_usb_serial_desc(uid, ser, sizeof ser), 50);
    EXPECT(ser[0] == 50 && ser[1] == 3 && utf16_eq(ser + 2, 48, "003600253133470F36383730"));

    const uint8_t *data;
    EXPECT(fcp_usb_get_descriptor(FCP_USB_DT_STRING, FCP_USB_STRI_SERIAL, ser, &data, &len) && data == ser &&
           len == 50);
    EXPECT(!fcp_usb_get_descriptor(FCP_USB_DT_STRING, FCP_USB_STRI_SERIAL, NULL, &data, &len));
    EXPECT(fcp_usb_get_descriptor(FCP_USB_DT_DEVICE, 0, ser, &data, &len) && data == fcp_usb_device_desc && len == 18);
    EXPECT(fcp_usb_get_descriptor(FCP_USB_DT_CONFIGURATION, 0, ser, &data, &len) && len == 50);
    EXPECT(fcp_usb_get_descriptor(FCP_USB_DT_BOS, 0, ser, &data, &len) && len == 40);
    EXPECT(!fcp_usb_get_descriptor(FCP_USB_DT_CONFIGURATION, 1, ser, &data, &len));
    EXPECT(!fcp_usb_get_descriptor(FCP_USB_DT_DEVICE_QUALIFIER, 0, ser, &data, &len));
    EXPECT(fcp_usb_vendor_request(FCP_USB_MS_VENDOR_CODE, 7, &data, &len) && len == 206);
    EXPECT(!fcp_usb_vendor_request(FCP_USB_MS_VENDOR_CODE, 8, &data, &len));
    EXPECT(!fcp_usb_vendor_request(0x02, 7, &data, &len));
}

int main(void)
{
    test_device();
    test_configuration();
    test_bos_and_msos();
    test_strings();
    TEST_DONE();
}
