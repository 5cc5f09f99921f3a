/* The system calls of the V4L2 backend, as a table, so that tests run it against a fake device at the ioctl boundary.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_CAMERA_V4L2_SYS_H
#define FILTERCAM_CAMERA_V4L2_SYS_H

#include <poll.h>
#include <stddef.h>
#include <sys/types.h>

#include "filtercam/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Each entry has the kernel call's signature and errno convention (ioctl's variadic argument is a pointer here). */
typedef struct fc_v4l2_sys {
    int (*open)(const char *path, int flags);
    int (*close)(int fd);
    int (*ioctl)(int fd, unsigned long request, void *arg);
    void *(*mmap)(void *addr, size_t len, int prot, int flags, int fd, off_t offset);
    int (*munmap)(void *addr, size_t len);
    /* Called with the device fd and the backend's wake-up eventfd; a fake answers for its own fds and passes
     * the others to the real poll(). */
    int (*poll)(struct pollfd *fds, nfds_t nfds, int timeout_ms);
    ssize_t (*write)(int fd, const void *buf, size_t len); /* sysfs trigger parameters */
} fc_v4l2_sys;

/* The real kernel. */
extern const fc_v4l2_sys fc_v4l2_sys_kernel;

/* fc_camera_open() for a "v4l2:" uri, through the given system-call table (which must outlive the camera). */
fc_result fc_camera_open_v4l2_sys(const char *uri, const fc_v4l2_sys *sys, fc_camera **out, char *err, size_t errlen);

/* fc_camera_list()'s V4L2 part through the given table: probes /dev/video0 … /dev/video63. */
fc_result fc_camera_v4l2_list_sys(const fc_v4l2_sys *sys, fc_camera_desc *out, size_t cap, size_t *count);

#ifdef __cplusplus
}
#endif
#endif
