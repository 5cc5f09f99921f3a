/* V4L2 capture cost: CPU time of one dequeue + release of a 1456 × 1088 frame through the V4L2 backend (against the
 * fake device at the ioctl boundary; the fake "sensor" filling the buffer is not timed) against a memcpy of the
 * frame's bytes, interleaved, for a zero-copy format (Y10) and a MIPI-packed one (Y10P, unpacked in C).
 *   bench_v4l2_capture [ROUNDS]      (default 200)
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <linux/videodev2.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_camera.h"
#include "camera/format.h"
#include "fake_v4l2.h"

static int run(uint32_t fourcc, int rounds)
{
    fake_v4l2_config c = {.formats = {fourcc}, .nformats = 1, .width = 1456, .height = 1088};
    fake_v4l2_reset(&c);
    fc_camera *cam = NULL;
    char err[FC_CAMERA_ERR_MAX];
    if (fc_camera_open_v4l2_sys("v4l2:" FAKE_V4L2_PATH, &fake_v4l2_sys, &cam, err, sizeof err) != FC_OK) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    if (fc_camera_configure(cam, &cfg, NULL) != FC_OK || fc_camera_start(cam) != FC_OK) {
        fprintf(stderr, "%s\n", fc_camera_last_error(cam));
        return 1;
    }
    fc_camera_format f;
    fc_format_lookup(fourcc, &f);
    const size_t bytes = fc_format_min_stride(&f, 1456) * 1088;
    uint8_t *src = malloc(bytes), *dst = malloc(bytes);
    double *t_deq = malloc((size_t)rounds * sizeof(double)), *t_cpy = malloc((size_t)rounds * sizeof(double));
    if (!src || !dst || !t_deq || !t_cpy) {
        return 1;
    }
    memset(src, 0x5a, bytes);
    uint64_t check = 0;
    for (int r = 0; r < rounds; r++) {
        fake_v4l2_produce(1);
        fc_camera_frame fr;
        double t0 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
        if (fc_camera_dequeue(cam, 1000, &fr) != FC_OK) {
            fprintf(stderr, "%s\n", fc_camera_last_error(cam));
            return 1;
        }
        check += ((const uint8_t *)fr.data)[r % 1000];
        fc_camera_release(cam, &fr);
        double t1 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
        memcpy(dst, src, bytes);
        check += dst[r % 1000];
        double t2 = bench_seconds(CLOCK_THREAD_CPUTIME_ID);
        src[r % bytes] ^= 1; /* keep the copy from being hoisted */
        t_deq[r] = t1 - t0;
        t_cpy[r] = t2 - t1;
    }
    printf("  %-5s (%zu wire bytes/frame): dequeue+release best %.1f us, memcpy best %.1f us; "
           "ratio best-of-%d %.3f, interleaved median %.3f%s\n",
           f.name, bytes, bench_min(t_deq, rounds) * 1e6, bench_min(t_cpy, rounds) * 1e6, rounds,
           bench_min(t_deq, rounds) / bench_min(t_cpy, rounds), bench_interleaved_ratio(t_deq, t_cpy, rounds),
           f.packing == FC_PACKING_MIPI ? " (unpacked in C: one pass over the frame)" : " (zero copy)");
    fc_camera_close(cam);
    free(src);
    free(dst);
    free(t_deq);
    free(t_cpy);
    return check == 0xffffffffffffffffull; /* never: uses the values */
}

int main(int argc, char **argv)
{
    const int rounds = argc > 1 ? atoi(argv[1]) : 200;
    if (rounds < 1) {
        return 2;
    }
    printf("V4L2 capture CPU time per dequeued 1456x1088 frame vs memcpy of the frame (fake device)\n");
    return run(V4L2_PIX_FMT_Y10, rounds) || run(V4L2_PIX_FMT_Y10P, rounds);
}
