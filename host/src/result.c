/* The one table of libfiltercam's result codes (host/include/filtercam/result.h): name, message and remedy.
 * Positive codes are the controller's protocol refusals; their text comes from the protocol's error table.
 * SPDX-License-Identifier: MIT */
#include "filtercam/result.h"

#include "fcproto/codes.h"

typedef struct result_text {
    const char *name, *message, *remedy;
} result_text;

#define UDEV_RULE                   "70-filtercam.rules"
#define CODE(code, message, remedy) [-(code)] = {#code, message, remedy}

static const result_text k_results[-FC_ERR_LAST_ + 1] = {
    CODE(FC_OK, "success", ""),
    CODE(FC_ERR_NULL_ARGUMENT, "a required pointer argument is NULL", "Pass every required argument."),
    CODE(FC_ERR_INVALID_ARGUMENT, "an argument is out of range or inconsistent",
         "Check the values passed to the call."),
    CODE(FC_ERR_CAPACITY, "a buffer or fixed-capacity structure is too small", "Pass a larger buffer."),
    CODE(FC_ERR_NO_MEMORY, "out of memory", "Free memory and retry."),
    CODE(FC_ERR_NO_SOLUTION, "the system has no solution", "Choose other parameters (e.g. a wider support)."),
    CODE(FC_ERR_NUMERICAL, "a numerical method failed or lost accuracy", "Check the inputs for extreme values."),
    CODE(FC_ERR_UNSUPPORTED, "not supported (by this combination of options, controller or transport)",
         "Choose a supported combination; for a controller check its capabilities (`filtercam gantry info`)."),
    CODE(FC_ERR_THREAD, "creating or joining a worker thread failed", "Lower the thread count or free resources."),
    CODE(FC_ERR_IO, "input/output error (file, USB or socket)",
         "Replug the device, restart the simulator or check "
         "the file."),
    CODE(FC_ERR_FORMAT, "malformed input data", "Check that the file or message is the one expected and not damaged."),
    CODE(FC_ERR_TIMEOUT, "the operation timed out (the device did not answer)",
         "Check that the device is powered and connected; replug it and retry."),
    CODE(FC_ERR_DEVICE, "device error", "Check the device; power-cycle it if the error persists."),
    CODE(FC_ERR_NO_DEVICE, "no such device, or it is not connected",
         "Connect the device (check the cable and `filtercam devices`), pass the right --device SERIAL, "
         "or start the simulator with `filtercam sim` and use --transport socket:PATH."),
    CODE(FC_ERR_ACCESS, "permission denied opening the device",
         "Install the udev rule: sudo cp host/udev/" UDEV_RULE " /etc/udev/rules.d/ && sudo udevadm control "
         "--reload && sudo udevadm trigger; add yourself to plugdev (sudo usermod -aG plugdev $USER, then log in "
         "again) and replug the device."),
    CODE(FC_ERR_BUSY, "the device is in use by another program",
         "Close the other program using the device (another filtercam process), then retry."),
    CODE(FC_ERR_DISCONNECTED, "the device was disconnected",
         "Reconnect the device; the client reopens it by serial number and re-reads its state."),
    CODE(FC_ERR_INTERRUPTED, "interrupted", ""),
    CODE(FC_ERR_STATE, "not allowed in the current state", "Bring the object into a state that allows the call."),
    CODE(FC_ERR_NO_SPACE, "no space left on the device", "Free space on the output device, then retry."),
    CODE(FC_ERR_PROTOCOL, "the peer violated the protocol",
         "Update the firmware and the host software to matching versions; report it with a log if it persists."),
    CODE(FC_ERR_VERSION, "protocol major version mismatch",
         "Update the host software or the firmware so both use the same protocol major version."),
    CODE(FC_ERR_CLOSED, "the handle is closing", ""),
    CODE(FC_ERR_AGAIN, "nothing available yet", ""),
    CODE(FC_ERR_STALL, "the USB endpoint stalled (request not supported or endpoint halted)", ""),
    CODE(FC_ERR_RANGE, "an index is out of range",
         "Use an index below the number of items (axes, inputs, "
         "controllers)."),
};

static const result_text k_unknown = {"UNKNOWN", "unknown result code", ""};

static const result_text *host_text(fc_result r)
{
    if (r > 0 || r < FC_ERR_LAST_ || !k_results[-r].name) {
        return &k_unknown;
    }
    return &k_results[-r];
}

const char *fc_result_name(fc_result r)
{
    return r > 0 ? fcp_err_name((fcp_err_t)r) : host_text(r)->name;
}

const char *fc_result_message(fc_result r)
{
    return r > 0 ? fcp_err_meaning((fcp_err_t)r) : host_text(r)->message;
}

const char *fc_result_remedy(fc_result r)
{
    return r > 0 ? fcp_err_remedy((fcp_err_t)r) : host_text(r)->remedy;
}
