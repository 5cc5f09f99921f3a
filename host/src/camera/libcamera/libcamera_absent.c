/* The libcamera backend when libfiltercam is built without libcamera (no libcamera-dev at configure time).
 * SPDX-License-Identifier: MIT */
#include "../camera_impl.h"

fc_result fc_camera_libcamera_open(fc_camera *cam, const char *rest)
{
    (void)rest;
    return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "this libfiltercam was built without libcamera: install "
                                                   "libcamera-dev (scripts/install-deps.sh) and rebuild");
}

fc_result fc_camera_libcamera_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen)
{
    (void)out;
    (void)cap;
    *count = 0;
    fc_camera_copy_err(err, errlen, "built without libcamera: its cameras are not listed");
    return FC_ERR_UNSUPPORTED;
}
