/* The libcamera backend as a loadable module: libfiltercam-libcamera.so, which libfiltercam dlopen()s only when a
 * libcamera: URI is opened or cameras are listed, so that libcamera (and liblttng-ust with it) is not loaded by
 * every program that links libfiltercam. The two entry points below are all the module exports.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_CAMERA_LIBCAMERA_MODULE_H
#define FILTERCAM_CAMERA_LIBCAMERA_MODULE_H

#include "../camera_impl.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The module's file name, looked up beside the object that holds libfiltercam (libfiltercam.so, the Python
 * extension, a program linking the static library), then on the library search path. */
#define FC_LIBCAMERA_MODULE_NAME "libfiltercam-libcamera.so"
/* Environment variable naming the module's path instead (an unusual install; tests point it at a missing file). */
#define FC_LIBCAMERA_MODULE_ENV  "FILTERCAM_LIBCAMERA_MODULE"

/* The layout the module was compiled against; the loader refuses a module built from another tree. */
#define FC_LIBCAMERA_MODULE_ABI ((uint32_t)(sizeof(struct fc_camera) * 256u + sizeof(fc_camera_ops)))

uint32_t fc_libcamera_module_abi(void);
/* fc_camera_libcamera_open / _list (camera_impl.h), implemented by the module. */
fc_result fc_libcamera_module_open(fc_camera *cam, const char *rest);
fc_result fc_libcamera_module_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
