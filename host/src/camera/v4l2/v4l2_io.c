/* The V4L2 backend's leaf: the ioctl with EINTR retried and the errno-to-remedy messages, which the open, controls
 * and streaming files share (it calls none of them).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <errno.h>
#include <string.h>

#include "v4l2_internal.h"

int v4l2_xioctl(v4l2_cam *v, unsigned long request, void *arg)
{
    int r;
    do {
        r = v->sys->ioctl(v->fd, request, arg);
    } while (r < 0 && errno == EINTR);
    return r;
}

fc_result v4l2_fail_errno(fc_camera *cam, int err, const char *what)
{
    switch (err) {
    case ENOENT:
        return fc_camera_fail(cam, FC_ERR_NO_DEVICE,
                              "%s: no such device; is the camera connected and its driver "
                              "loaded? `filtercam camera list` shows the cameras present",
                              what);
    case EACCES:
    case EPERM:
        return fc_camera_fail(cam, FC_ERR_ACCESS,
                              "%s: permission denied; add your user to the 'video' group "
                              "(sudo usermod -aG video $USER) and log in again",
                              what);
    case EBUSY:
        return fc_camera_fail(cam, FC_ERR_BUSY,
                              "%s: the camera is in use by another program; close it (`fuser "
                              "-v /dev/videoN` names it) and try again",
                              what);
    case ENODEV:
    case ENXIO:
        return fc_camera_fail(cam, FC_ERR_DISCONNECTED,
                              "%s: the camera is gone (unplugged or its driver removed); "
                              "reconnect it and open it again",
                              what);
    case ENOMEM:
        return fc_camera_fail(cam, FC_ERR_NO_MEMORY, "%s: out of memory; use fewer or smaller buffers", what);
    default:
        return fc_camera_fail(cam, FC_ERR_IO, "%s: %s", what, strerror(err));
    }
}
