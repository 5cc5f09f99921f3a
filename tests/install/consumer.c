/* A program that knows libfiltercam only through its installed headers and pkg-config file: every public header,
 * a few calls from each area, linked against libfiltercam.so.
 * SPDX-License-Identifier: MIT */
#include <filtercam/basis.h>
#include <filtercam/camera.h>
#include <filtercam/device.h>
#include <filtercam/export.h>
#include <filtercam/forward.h>
#include <filtercam/gantry.h>
#include <filtercam/geometry.h>
#include <filtercam/reconstruct.h>
#include <filtercam/result.h>
#include <filtercam/source.h>
#include <filtercam/transport.h>
#include <stdio.h>
#include <string.h>

int main(void)
{
    int failures = 0;
    if (strcmp(fc_result_name(FC_ERR_TIMEOUT), "FC_ERR_TIMEOUT") != 0) {
        failures++;
    }
    fc_filter1d hat;
    double v = 0.0;
    if (fc_basis_filter(FC_BASIS_HAT, &hat) != FC_OK || fc_filter_integral(&hat, &v) != FC_OK || v < 0.999 ||
        v > 1.001) {
        failures++;
    }
    fc_gantry_options o;
    fc_gantry_options_init(&o);
    if (o.size != sizeof o || o.size < FC_GANTRY_OPTIONS_SIZE_1_0) {
        failures++;
    }
    fc_transport *t = NULL;
    if (fc_transport_open_spec("no-such-transport", NULL, &t) != FC_ERR_INVALID_ARGUMENT || t) {
        failures++;
    }
    /* "libcamera:" without an id is refused by the libcamera module (found beside libfiltercam.so), or reported
     * unsupported when the module is not installed; check_installed.sh says which it must be. */
    fc_camera *cam = NULL;
    char err[FC_CAMERA_ERR_MAX] = "";
    fc_result rc = fc_camera_open("libcamera:", &cam, err, sizeof err);
    if (rc == FC_ERR_INVALID_ARGUMENT && !cam) {
        printf("libcamera backend: module loaded\n");
    } else if (rc == FC_ERR_UNSUPPORTED && !cam && strstr(err, "libfiltercam-libcamera.so")) {
        printf("libcamera backend: module missing\n");
    } else {
        failures++;
    }
    if (failures) {
        fprintf(stderr, "%d check(s) failed\n", failures);
    }
    return failures != 0;
}
