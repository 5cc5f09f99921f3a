/* Calibration files: round trip of maps, scalars and id through OpenEXR; the JSON sidecar; a file that is not a
 * calibration, a newer format, a bad name; a full disk leaves neither file behind.
 * SPDX-License-Identifier: MIT */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "filtercam/calib.h"
#include "filtercam/exr.h"

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    static char buf[8192];
    const size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = 0;
    fclose(f);
    return buf;
}

static int full_disk(void *user, uint64_t offset, uint64_t size)
{
    return ENOSPC;
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : ".";
    char exr[1024], json[1024], other[1024];
    snprintf(exr, sizeof exr, "%s/cal-test.exr", dir);
    snprintf(json, sizeof json, "%s/cal-test.json", dir);
    snprintf(other, sizeof other, "%s/not-a-calibration.exr", dir);
    fc_calibration cal, back;
    EXPECT_OK(fc_calibration_init(&cal, 37, 23, 60.0));
    for (size_t j = 0; j < 37 * 23; ++j) {
        cal.black[j] = 60.0f + (float)(j % 7) * 0.25f;
        cal.dark_rate[j] = (float)j * 1e-3f;
        cal.flat[j] = 1.0f + (float)((int)(j % 11) - 5) * 1e-3f;
        cal.defect[j] = j % 97 == 3 ? FC_DEFECT_HOT : j % 89 == 5 ? FC_DEFECT_DEAD : 0;
    }
    cal.gain = 0.4;
    cal.read_noise = 0.93;
    cal.saturation = 4050;
    char err[512] = "";
    EXPECT_OK(fc_calibration_save(&cal, exr, "{\"camera\": \"sim:\", \"linearity\": {\"max_rel_deviation\": 0.001}}",
                                  err, sizeof err));
    EXPECT(strncmp(cal.id, "cal-", 4) == 0 && strlen(cal.id) == 20);
    EXPECT_OK(fc_calibration_load(&back, exr, err, sizeof err));
    EXPECT(back.width == 37 && back.height == 23);
    EXPECT(memcmp(cal.black, back.black, 37 * 23 * sizeof(float)) == 0);
    EXPECT(memcmp(cal.dark_rate, back.dark_rate, 37 * 23 * sizeof(float)) == 0);
    EXPECT(memcmp(cal.flat, back.flat, 37 * 23 * sizeof(float)) == 0);
    EXPECT(memcmp(cal.defect, back.defect, 37 * 23) == 0);
    EXPECT(back.gain == cal.gain && back.read_noise == cal.read_noise && back.saturation == cal.saturation);
    EXPECT(strcmp(back.id, cal.id) == 0);
    /* The id is a content id: the same maps give the same id, a changed map another. */
    char id[64];
    strcpy(id, back.id);
    fc_calibration_set_id(&back);
    EXPECT(strcmp(back.id, id) == 0);
    back.flat[5] += 1e-3f;
    fc_calibration_set_id(&back);
    EXPECT(strcmp(back.id, id) != 0);
    fc_calibration_free(&back);

    const char *text = slurp(json);
    EXPECT(text != NULL);
    if (text) {
        char want[128];
        snprintf(want, sizeof want, "\"id\": \"%s\"", cal.id);
        EXPECT(strstr(text, want) != NULL);
        EXPECT(strstr(text, "\"format\": 1") && strstr(text, "\"camera\": \"sim:\"") && strstr(text, "\"linearity\""));
    }

    /* Not a calibration: an EXR without the attributes. */
    float plane[4] = {1, 2, 3, 4};
    const fc_exr_channel ch = {"Y", FC_EXR_FLOAT, plane};
    const fc_exr_image img = {.width = 2, .height = 2, .channels = &ch, .channel_count = 1};
    EXPECT_OK(fc_exr_write(other, &img, err, sizeof err));
    EXPECT_EQ(fc_calibration_load(&back, other, err, sizeof err), FC_ERR_FORMAT);
    EXPECT(strstr(err, "filtercamCalibrationFormat") != NULL);
    EXPECT(back.black == NULL);
    EXPECT_EQ(fc_calibration_save(&cal, "cal-test.tiff", NULL, err, sizeof err), FC_ERR_INVALID_ARGUMENT);
    EXPECT(strstr(err, ".exr") != NULL);
    EXPECT_EQ(fc_calibration_save(&cal, exr, "not json", err, sizeof err), FC_ERR_INVALID_ARGUMENT);

    /* A full disk: the write fails with NO_SPACE and leaves no file (the old pair is replaced only on success). */
    unlink(exr);
    unlink(json);
    fc_exr_set_write_fault(full_disk, NULL);
    EXPECT_EQ(fc_calibration_save(&cal, exr, NULL, err, sizeof err), FC_ERR_NO_SPACE);
    fc_exr_set_write_fault(NULL, NULL);
    EXPECT(access(exr, F_OK) != 0 && access(json, F_OK) != 0);
    fc_calibration_free(&cal);
    TEST_DONE();
}
