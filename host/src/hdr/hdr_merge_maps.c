/* The merge's layout of the calibration maps (hdr_merge_maps.h): derivation and the cache in the calibration.
 * SPDX-License-Identifier: MIT */
#include "hdr_merge_maps.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>

#include "common/big_alloc.h"

/* The header before the planes: what they were derived from, and who uses them. */
struct hdr_merge_maps {
    const float *black, *dark_rate, *flat;
    const uint8_t *defect;
    uint32_t width, height, revision;
    double gain;
    uint32_t users; /* merges using the cached planes now; under cache_lock */
    int cached;     /* 0: this merge's own, freed at release */
};

#define HEADER_BYTES 128 /* the planes start at a multiple of 16 bytes after it */
_Static_assert(sizeof(hdr_merge_maps) <= HEADER_BYTES, "header larger than its room");

/* Guards fc_calibration.merge_maps of every calibration: merges of one calibration may run in several threads. */
static pthread_mutex_t cache_lock = PTHREAD_MUTEX_INITIALIZER;

static float *planes(hdr_merge_maps *m)
{
    return (float *)((char *)m + HEADER_BYTES);
}

static int derived_from(const hdr_merge_maps *m, const fc_calibration *cal)
{
    return m->black == cal->black && m->dark_rate == cal->dark_rate && m->flat == cal->flat &&
           m->defect == cal->defect && m->width == cal->width && m->height == cal->height &&
           m->revision == __atomic_load_n(&cal->revision, __ATOMIC_ACQUIRE) && m->gain == cal->gain;
}

static hdr_merge_maps *derive(const fc_calibration *cal, float g)
{
    const uint32_t cols = cal->width / HDR_GROUP * HDR_GROUP;
    const size_t plane = hdr_merge_maps_plane(cal);
    const size_t bytes = HDR_PLANES * plane * sizeof(float);
    hdr_merge_maps *m = big_alloc_zeroed(HEADER_BYTES + bytes);
    if (!m) {
        return NULL;
    }
    *m = (hdr_merge_maps){.black = cal->black,
                          .dark_rate = cal->dark_rate,
                          .flat = cal->flat,
                          .defect = cal->defect,
                          .width = cal->width,
                          .height = cal->height,
                          .revision = __atomic_load_n(&cal->revision, __ATOMIC_ACQUIRE),
                          .gain = cal->gain};
    float *p = planes(m);
    for (uint32_t y = 0; y < cal->height; ++y) {
        for (uint32_t x = 0; x < cols; ++x) {
            const size_t j = (size_t)y * cal->width + x, i = (size_t)y * cols + x;
            p[HDR_PLANE_BLACK * plane + i] = cal->black[j];
            p[HDR_PLANE_DARK * plane + i] = cal->dark_rate[j];
            p[HDR_PLANE_GA * plane + i] = cal->defect[j] ? NAN : g * cal->flat[j];
        }
    }
    return m;
}

const float *hdr_merge_maps_acquire(const fc_calibration *cal, float g, hdr_merge_maps **held)
{
    fc_calibration *owner = (fc_calibration *)cal; /* the cache is the library's part of the calibration */
    pthread_mutex_lock(&cache_lock);
    hdr_merge_maps *m = owner->merge_maps;
    if (m && derived_from(m, cal)) {
        m->users++;
    } else if (!m || m->users == 0) { /* stale and unused: replace it */
        free(m);
        m = owner->merge_maps = derive(cal, g);
        if (m) {
            m->cached = 1;
            m->users = 1;
        }
    } else {
        m = NULL; /* another merge uses the cached planes with other constants: derive this merge's own */
    }
    pthread_mutex_unlock(&cache_lock);
    if (!m) {
        m = derive(cal, g);
    }
    *held = m;
    return m ? planes(m) : NULL;
}

void hdr_merge_maps_release(hdr_merge_maps *held)
{
    if (!held) {
        return;
    }
    pthread_mutex_lock(&cache_lock);
    const int own = !held->cached;
    held->users -= held->cached ? 1u : 0u;
    pthread_mutex_unlock(&cache_lock);
    if (own) {
        free(held);
    }
}
