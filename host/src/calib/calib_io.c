/* Calibration files: the maps in OpenEXR (through the exr module) with the scalars as attributes, a JSON sidecar
 * for people and tools, and a content id.
 * SPDX-License-Identifier: MIT */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "errmsg.h"
#include "exr/atomic_file.h"
#include "filtercam/calib.h"
#include "filtercam/exr.h"

static uint64_t fnv1a(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; ++i) {
        h = (h ^ b[i]) * 0x100000001B3ull;
    }
    return h;
}

void fc_calibration_set_id(fc_calibration *cal)
{
    if (!cal || !cal->black) {
        return;
    }
    const size_t n = (size_t)cal->width * cal->height;
    uint64_t h = 0xCBF29CE484222325ull;
    const double scalars[3] = {cal->gain, cal->read_noise, cal->saturation};
    h = fnv1a(h, &cal->width, sizeof cal->width);
    h = fnv1a(h, &cal->height, sizeof cal->height);
    h = fnv1a(h, scalars, sizeof scalars);
    h = fnv1a(h, cal->black, n * sizeof *cal->black);
    h = fnv1a(h, cal->dark_rate, n * sizeof *cal->dark_rate);
    h = fnv1a(h, cal->flat, n * sizeof *cal->flat);
    h = fnv1a(h, cal->defect, n * sizeof *cal->defect);
    snprintf(cal->id, sizeof cal->id, "cal-%016" PRIx64, h);
}

/* "x.exr" → "x.json" into out. */
static int sidecar_path(const char *exr_path, char *out, size_t len)
{
    const size_t n = strlen(exr_path);
    if (n < 5 || strcmp(exr_path + n - 4, ".exr") != 0 || n + 2 > len) {
        return -1;
    }
    memcpy(out, exr_path, n - 4);
    strcpy(out + n - 4, ".json");
    return 0;
}

static fc_result write_sidecar(const fc_calibration *cal, const char *path, const char *extra, char *err, size_t errlen)
{
    char head[1024];
    const int len =
        snprintf(head, sizeof head,
                 "{\n  \"kind\": \"filtercam-camera-calibration\",\n  \"format\": %d,\n  \"id\": \"%s\",\n"
                 "  \"width\": %u,\n  \"height\": %u,\n  \"gain_dn_per_e\": %.17g,\n"
                 "  \"read_noise_dn\": %.17g,\n  \"saturation_dn\": %.17g",
                 FC_CALIBRATION_FORMAT, cal->id, cal->width, cal->height, cal->gain, cal->read_noise, cal->saturation);
    /* extra is an object's text: splice its members after ours. */
    const char *body = NULL, *end = NULL;
    if (extra) {
        body = strchr(extra, '{');
        end = strrchr(extra, '}');
        if (!body || !end || end < body) {
            return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT,
                           "the calibration's extra metadata is not a JSON object");
        }
        body++;
        while (body < end && strchr(" \t\r\n", *body)) {
            body++;
        }
    }
    fc_atomic_file f;
    fc_result r = fc_atomic_open(&f, path, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    uint64_t off = 0;
    r = fc_atomic_pwrite(&f, head, (uint64_t)len, off, err, errlen);
    off += (uint64_t)len;
    if (r == FC_OK && body && body < end) {
        r = fc_atomic_pwrite(&f, ",\n  ", 4, off, err, errlen);
        off += 4;
        if (r == FC_OK) {
            r = fc_atomic_pwrite(&f, body, (uint64_t)(end - body), off, err, errlen);
        }
        off += (uint64_t)(end - body);
    }
    if (r == FC_OK) {
        r = fc_atomic_pwrite(&f, "\n}\n", 3, off, err, errlen);
    }
    if (r != FC_OK) {
        fc_atomic_discard(&f);
        return r;
    }
    return fc_atomic_commit(&f, err, errlen);
}

fc_result fc_calibration_save(fc_calibration *cal, const char *exr_path, const char *extra_json, char *err,
                              size_t errlen)
{
    if (!exr_path) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "no calibration file name given");
    }
    fc_result r = fc_calibration_check(cal, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    char json_path[4096];
    if (sidecar_path(exr_path, json_path, sizeof json_path) != 0) {
        return fc_fail(err, errlen, FC_ERR_INVALID_ARGUMENT, "%s: a calibration file name must end in .exr", exr_path);
    }
    if (!cal->id[0]) {
        fc_calibration_set_id(cal);
    }
    const size_t n = (size_t)cal->width * cal->height;
    uint32_t *defect = malloc(n * sizeof *defect);
    if (!defect) {
        return fc_fail(err, errlen, FC_ERR_NO_MEMORY, "no memory for the defect channel");
    }
    for (size_t j = 0; j < n; ++j) {
        defect[j] = cal->defect[j];
    }
    const fc_exr_channel ch[4] = {{"black", FC_EXR_FLOAT, cal->black},
                                  {"dark_rate", FC_EXR_FLOAT, cal->dark_rate},
                                  {"flat", FC_EXR_FLOAT, cal->flat},
                                  {"defect", FC_EXR_UINT, defect}};
    const fc_exr_attr at[5] = {
        {.name = "filtercamCalibrationFormat", .type = FC_EXR_ATTR_INT, .count = 1, .value.i = FC_CALIBRATION_FORMAT},
        {.name = "filtercamCalibrationId", .type = FC_EXR_ATTR_STRING, .count = 1, .value.s = cal->id},
        {.name = "gainDnPerElectron", .type = FC_EXR_ATTR_DOUBLE, .count = 1, .value.d = cal->gain},
        {.name = "readNoiseDn", .type = FC_EXR_ATTR_DOUBLE, .count = 1, .value.d = cal->read_noise},
        {.name = "saturationDn", .type = FC_EXR_ATTR_DOUBLE, .count = 1, .value.d = cal->saturation}};
    const fc_exr_image img = {.width = (int32_t)cal->width,
                              .height = (int32_t)cal->height,
                              .compression = FC_EXR_ZIP,
                              .channels = ch,
                              .channel_count = 4,
                              .attrs = at,
                              .attr_count = 5};
    r = fc_exr_write(exr_path, &img, err, errlen);
    free(defect);
    return r == FC_OK ? write_sidecar(cal, json_path, extra_json, err, errlen) : r;
}

fc_result fc_calibration_load(fc_calibration *cal, const char *exr_path, char *err, size_t errlen)
{
    if (!cal || !exr_path) {
        return fc_fail(err, errlen, FC_ERR_NULL_ARGUMENT, "calibration and file name required");
    }
    memset(cal, 0, sizeof *cal);
    fc_exr_reader *rd = NULL;
    fc_result r = fc_exr_open(exr_path, &rd, err, errlen);
    if (r != FC_OK) {
        return r;
    }
    fc_exr_attr fmt, id, g, rn, sat;
    r = fc_exr_attr_get(rd, "filtercamCalibrationFormat", FC_EXR_ATTR_INT, &fmt, err, errlen);
    if (r == FC_OK && fmt.value.i > FC_CALIBRATION_FORMAT) {
        r = fc_fail(err, errlen, FC_ERR_FORMAT, "%s: calibration format %d is newer than this filtercam's (%d)",
                    exr_path, fmt.value.i, FC_CALIBRATION_FORMAT);
    }
    if (r == FC_OK) {
        r = fc_exr_attr_get(rd, "filtercamCalibrationId", FC_EXR_ATTR_STRING, &id, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_exr_attr_get(rd, "gainDnPerElectron", FC_EXR_ATTR_DOUBLE, &g, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_exr_attr_get(rd, "readNoiseDn", FC_EXR_ATTR_DOUBLE, &rn, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_exr_attr_get(rd, "saturationDn", FC_EXR_ATTR_DOUBLE, &sat, err, errlen);
    }
    if (r == FC_OK) {
        r = fc_calibration_init(cal, (uint32_t)fc_exr_width(rd), (uint32_t)fc_exr_height(rd), 0.0);
    }
    uint32_t *defect = NULL;
    if (r == FC_OK) {
        const size_t n = (size_t)cal->width * cal->height;
        defect = malloc(n * sizeof *defect);
        const fc_exr_channel ch[4] = {{"black", FC_EXR_FLOAT, cal->black},
                                      {"dark_rate", FC_EXR_FLOAT, cal->dark_rate},
                                      {"flat", FC_EXR_FLOAT, cal->flat},
                                      {"defect", FC_EXR_UINT, defect}};
        r = defect ? fc_exr_read(rd, ch, 4, err, errlen) : FC_ERR_NO_MEMORY;
        for (size_t j = 0; r == FC_OK && j < n; ++j) {
            cal->defect[j] = (uint8_t)defect[j];
        }
        cal->gain = g.value.d;
        cal->read_noise = rn.value.d;
        cal->saturation = sat.value.d;
        snprintf(cal->id, sizeof cal->id, "%s", id.value.s);
        if (r == FC_OK) {
            r = fc_calibration_check(cal, err, errlen);
        }
    }
    free(defect);
    fc_exr_close(rd);
    if (r != FC_OK) {
        fc_calibration_free(cal);
    }
    return r;
}
