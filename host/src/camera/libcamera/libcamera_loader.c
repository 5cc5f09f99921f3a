/* libcamera: URIs and the libcamera camera list through the module libfiltercam-libcamera.so, loaded on first use.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "libcamera_module.h"

static struct {
    pthread_once_t once;
    fc_result (*open)(fc_camera *cam, const char *rest);
    fc_result (*list)(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen);
    char err[1024]; /* why the module is not there; set once (cut to FC_CAMERA_ERR_MAX where copied) */
} g_module = {.once = PTHREAD_ONCE_INIT};

static const char k_remedy[] = "install libcamera and libcamera-dev (scripts/install-deps.sh) and rebuild filtercam, "
                               "or set " FC_LIBCAMERA_MODULE_ENV " to the module's path; the other cameras work";

/* dlopen the module beside the object holding this code; *path is set to what was tried last. */
static void *open_module(char *path, size_t pathlen)
{
    const char *env = getenv(FC_LIBCAMERA_MODULE_ENV);
    if (env && env[0]) {
        snprintf(path, pathlen, "%s", env);
        return dlopen(env, RTLD_NOW | RTLD_LOCAL);
    }
    Dl_info info;
    if (dladdr((void *)&open_module, &info) && info.dli_fname) {
        const char *slash = strrchr(info.dli_fname, '/');
        if (slash) {
            snprintf(path, pathlen, "%.*s/%s", (int)(slash - info.dli_fname), info.dli_fname, FC_LIBCAMERA_MODULE_NAME);
            void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
            if (h) {
                return h;
            }
        }
    }
    snprintf(path, pathlen, "%s", FC_LIBCAMERA_MODULE_NAME);
    return dlopen(FC_LIBCAMERA_MODULE_NAME, RTLD_NOW | RTLD_LOCAL);
}

static void load_module(void)
{
    char path[256];
    void *h = open_module(path, sizeof path);
    if (!h) {
        const char *why = dlerror();
        snprintf(g_module.err, sizeof g_module.err, "the libcamera backend module %s did not load (%s): %s", path,
                 why ? why : "unknown reason", k_remedy);
        return;
    }
    uint32_t (*abi)(void) = (uint32_t (*)(void))dlsym(h, "fc_libcamera_module_abi");
    if (!abi || abi() != FC_LIBCAMERA_MODULE_ABI) {
        snprintf(g_module.err, sizeof g_module.err,
                 "the libcamera backend module %s was built from another filtercam "
                 "(its camera layout differs): install the module of this build",
                 path);
        return; /* left loaded: unloading a module that started libcamera's threads is not safe */
    }
    g_module.open = (fc_result (*)(fc_camera *, const char *))dlsym(h, "fc_libcamera_module_open");
    g_module.list =
        (fc_result (*)(fc_camera_desc *, size_t, size_t *, char *, size_t))dlsym(h, "fc_libcamera_module_list");
    if (!g_module.open || !g_module.list) {
        g_module.open = NULL;
        g_module.list = NULL;
        snprintf(g_module.err, sizeof g_module.err, "the libcamera backend module %s lacks its entry points: %s", path,
                 k_remedy);
    }
}

static int module_ready(void)
{
    pthread_once(&g_module.once, load_module);
    return g_module.open != NULL;
}

fc_result fc_camera_libcamera_open(fc_camera *cam, const char *rest)
{
    if (!module_ready()) {
        return fc_camera_fail(cam, FC_ERR_UNSUPPORTED, "%s", g_module.err);
    }
    return g_module.open(cam, rest);
}

fc_result fc_camera_libcamera_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen)
{
    *count = 0;
    if (!module_ready()) {
        fc_camera_copy_err(err, errlen, g_module.err);
        return FC_ERR_UNSUPPORTED;
    }
    return g_module.list(out, cap, count, err, errlen);
}
