/* SPDX-License-Identifier: MIT */
/* Discovery of filtercam controllers on the USB bus by VID/PID and serial number; permission errors reported. */
#include <string.h>

#include "fcproto/usb.h"
#include "transport/libusb/usb_internal.h"

int fc_usb_map_err(int e)
{
    switch (e) {
    case LIBUSB_SUCCESS:
        return FC_OK;
    case LIBUSB_ERROR_ACCESS:
        return FC_ERR_ACCESS;
    case LIBUSB_ERROR_NO_DEVICE:
    case LIBUSB_ERROR_NOT_FOUND:
        return FC_ERR_DISCONNECTED;
    case LIBUSB_ERROR_BUSY:
        return FC_ERR_BUSY;
    case LIBUSB_ERROR_TIMEOUT:
        return FC_ERR_TIMEOUT;
    case LIBUSB_ERROR_NO_MEM:
        return FC_ERR_NO_MEMORY;
    case LIBUSB_ERROR_INTERRUPTED:
        return FC_ERR_INTERRUPTED;
    case LIBUSB_ERROR_NOT_SUPPORTED:
        return FC_ERR_UNSUPPORTED;
    default:
        return FC_ERR_IO;
    }
}

/* Read string descriptor `idx` as ASCII into buf ("" when absent or unreadable). */
static void read_string(libusb_device_handle *h, uint8_t idx, char *buf, size_t cap)
{
    buf[0] = 0;
    if (!idx) {
        return;
    }
    int n = libusb_get_string_descriptor_ascii(h, idx, (unsigned char *)buf, (int)cap);
    buf[n > 0 && (size_t)n < cap ? n : 0] = 0;
}

/* Describe one device; opens it to read its strings. On success *hout keeps the handle open (if hout). */
static int probe(libusb_device *dev, const struct libusb_device_descriptor *d, fc_device_info *info,
                 libusb_device_handle **hout)
{
    memset(info, 0, sizeof *info);
    info->vid = d->idVendor;
    info->pid = d->idProduct;
    info->bus = libusb_get_bus_number(dev);
    info->address = libusb_get_device_address(dev);
    libusb_device_handle *h = NULL;
    int rc = libusb_open(dev, &h);
    if (rc != LIBUSB_SUCCESS) {
        info->access = rc == LIBUSB_ERROR_NO_DEVICE ? FC_ERR_DISCONNECTED : fc_usb_map_err(rc);
        return info->access;
    }
    read_string(h, d->iSerialNumber, info->serial, sizeof info->serial);
    read_string(h, d->iProduct, info->product, sizeof info->product);
    info->access = FC_OK;
    if (hout) {
        *hout = h;
    } else {
        libusb_close(h);
    }
    return FC_OK;
}

static int is_controller(const struct libusb_device_descriptor *d)
{
    return d->idVendor == FCP_USB_VID && d->idProduct == FCP_USB_PID;
}

static int find_open(libusb_context *ctx, const char *serial, int claim, libusb_device_handle **hout,
                     fc_device_info *info)
{
    libusb_device **list = NULL;
    ssize_t n = libusb_get_device_list(ctx, &list);
    if (n < 0) {
        return fc_usb_map_err((int)n);
    }
    int result = FC_ERR_NO_DEVICE;
    for (ssize_t i = 0; i < n; i++) {
        struct libusb_device_descriptor d;
        if (libusb_get_device_descriptor(list[i], &d) != LIBUSB_SUCCESS || !is_controller(&d)) {
            continue;
        }
        libusb_device_handle *h = NULL;
        int rc = probe(list[i], &d, info, &h);
        if (rc != FC_OK) {
            if (rc == FC_ERR_ACCESS || (rc != FC_ERR_DISCONNECTED && result == FC_ERR_NO_DEVICE)) {
                result = rc;
            }
            continue;
        }
        /* The PID is pid.codes' shared test PID: the product string tells our controller from others. */
        if (strcmp(info->product, FCP_USB_STR_PRODUCT) != 0 ||
            (serial && *serial && strcmp(serial, info->serial) != 0)) {
            libusb_close(h);
            continue;
        }
        rc = libusb_set_auto_detach_kernel_driver(h, 1);
        (void)rc; /* LIBUSB_ERROR_NOT_SUPPORTED off Linux: nothing to detach then */
        rc = claim ? libusb_claim_interface(h, FCP_USB_IF_PROTOCOL) : LIBUSB_SUCCESS;
        if (rc != LIBUSB_SUCCESS) {
            libusb_close(h);
            result = fc_usb_map_err(rc);
            continue;
        }
        *hout = h;
        result = FC_OK;
        break;
    }
    libusb_free_device_list(list, 1);
    return result;
}

int fc_usb_find_open(libusb_context *ctx, const char *serial, libusb_device_handle **hout, fc_device_info *info)
{
    return find_open(ctx, serial, 1, hout, info);
}

int fc_usb_find_open_unclaimed(libusb_context *ctx, const char *serial, libusb_device_handle **hout,
                               fc_device_info *info)
{
    return find_open(ctx, serial, 0, hout, info);
}

void fc_usb_release_close(libusb_device_handle *h)
{
    if (!h) {
        return;
    }
    int rc = libusb_release_interface(h, FCP_USB_IF_PROTOCOL);
    (void)rc; /* fails harmlessly when the device is already gone */
    libusb_close(h);
}

fc_result fc_device_list(fc_device_info *out, size_t cap, size_t *count)
{
    if (!count || (!out && cap)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    *count = 0;
    libusb_context *ctx = NULL;
    int rc = libusb_init(&ctx);
    if (rc != LIBUSB_SUCCESS) {
        return fc_usb_map_err(rc);
    }
    libusb_device **list = NULL;
    ssize_t n = libusb_get_device_list(ctx, &list);
    if (n < 0) {
        libusb_exit(ctx);
        return fc_usb_map_err((int)n);
    }
    for (ssize_t i = 0; i < n; i++) {
        struct libusb_device_descriptor d;
        if (libusb_get_device_descriptor(list[i], &d) != LIBUSB_SUCCESS || !is_controller(&d)) {
            continue;
        }
        fc_device_info info;
        int prc = probe(list[i], &d, &info, NULL);
        if (prc == FC_ERR_DISCONNECTED || (prc == FC_OK && strcmp(info.product, FCP_USB_STR_PRODUCT) != 0)) {
            continue; /* gone, or another project's device on the shared test PID */
        }
        if (*count < cap) {
            out[*count] = info;
        }
        (*count)++;
    }
    libusb_free_device_list(list, 1);
    libusb_exit(ctx);
    return FC_OK;
}
