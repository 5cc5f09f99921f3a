/* The simulated camera at 1456 × 1088: a full frame (forward model + sensor model) against the forward model's own
 * rendering of the same frame, in the same process, interleaved; the sensor model alone for reference. Times are
 * process CPU time (every thread), which a loaded machine disturbs far less than wall time.
 *   bench_sim_sensor [ROUNDS] [ORDER] [THREADS]      (defaults 5, 4, 1)
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>

#include "bench_camera.h"
#include "filtercam/camera_sim.h"

int main(int argc, char **argv)
{
    const int rounds = argc > 1 ? atoi(argv[1]) : 5;
    const int order = argc > 2 ? atoi(argv[2]) : 4;
    const int threads = argc > 3 ? atoi(argv[3]) : 1;
    if (rounds < 1 || order < 1 || threads < 1) {
        fprintf(stderr, "usage: bench_sim_sensor [ROUNDS] [ORDER] [THREADS]\n");
        return 2;
    }
    char uri[128], err[FC_CAMERA_ERR_MAX];
    snprintf(uri, sizeof uri, "sim:?width=1456&height=1088&order=%d&threads=%d", order, threads);
    fc_camera *cam = NULL;
    if (fc_camera_open(uri, &cam, err, sizeof err) != FC_OK) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    fc_camera_config cfg;
    fc_camera_config_init(&cfg);
    cfg.buffers = 1;
    if (fc_camera_configure(cam, &cfg, NULL) != FC_OK || fc_camera_start(cam) != FC_OK) {
        fprintf(stderr, "%s\n", fc_camera_last_error(cam));
        return 1;
    }
    /* The forward model alone, with the simulated camera's own geometry, scene and options. */
    fc_sim_camera_config sc;
    fc_sim_camera_config_default(&sc);
    sc.scene.forward.order = order;
    sc.scene.forward.threads = threads;
    fc_source led;
    const fc_pose pose = {.centre = {0, 0, 200}, .normal = {0, 0, -1}, .rotation = 0};
    fc_filter1d open;
    if (fc_source_led(&led, &pose, 1.0, 2.0, 1e-3) != FC_OK || fc_filter_open(0.5, &open) != FC_OK) {
        return 1;
    }
    const fc_head_filter filter = {.fx = &open, .scaling = FC_FILTER_TRANSMISSION, .kappa = 1.0};
    const fc_sensor_model *m = &sc.sensor;
    const fc_scan_geometry g = {.h = sc.scene.filter_h_mm,
                                .d = sc.scene.d_mm,
                                .nx = 1,
                                .ny = 1,
                                .pitch_x = m->pitch_x_mm,
                                .pitch_y = m->pitch_y_mm,
                                .width = m->width,
                                .height = m->height};
    const size_t n = (size_t)m->width * (size_t)m->height;
    double *irr = malloc(n * sizeof *irr);
    uint16_t *raw = malloc(n * sizeof *raw);
    fc_sensor *sensor = NULL;
    sc.sensor.threads = threads;
    if (!irr || !raw || fc_sensor_create(&sc.sensor, &sensor, err, sizeof err) != FC_OK) {
        return 1;
    }
    double *t_fwd = malloc((size_t)rounds * sizeof(double)), *t_cam = malloc((size_t)rounds * sizeof(double));
    double *t_sens = malloc((size_t)rounds * sizeof(double));
    if (!t_fwd || !t_cam || !t_sens) {
        return 1;
    }
    for (int r = 0; r < rounds; r++) {
        double t0 = bench_seconds(CLOCK_PROCESS_CPUTIME_ID);
        if (fc_forward_image(&led, &g, 0, 0, &filter, &sc.scene.forward, irr, n) != FC_OK) {
            return 1;
        }
        double t1 = bench_seconds(CLOCK_PROCESS_CPUTIME_ID);
        fc_camera_frame f;
        if (fc_camera_dequeue(cam, -1, &f) != FC_OK) {
            fprintf(stderr, "%s\n", fc_camera_last_error(cam));
            return 1;
        }
        double t2 = bench_seconds(CLOCK_PROCESS_CPUTIME_ID);
        fc_camera_release(cam, &f);
        double t3 = bench_seconds(CLOCK_PROCESS_CPUTIME_ID);
        if (fc_sensor_expose(sensor, irr, n, 10000, 1, (uint64_t)r, raw, n) != FC_OK) {
            return 1;
        }
        double t4 = bench_seconds(CLOCK_PROCESS_CPUTIME_ID);
        t_fwd[r] = t1 - t0;
        t_cam[r] = t2 - t1;
        t_sens[r] = t4 - t3;
    }
    const double best_fwd = bench_min(t_fwd, rounds), best_cam = bench_min(t_cam, rounds);
    printf("simulated camera 1456x1088, forward order %d, %d thread(s), %d interleaved rounds\n", order, threads,
           rounds);
    printf("  forward model alone      best %.3f s CPU\n", best_fwd);
    printf("  full frame (fwd+sensor)  best %.3f s CPU = %.2f frames per CPU second\n", best_cam, 1.0 / best_cam);
    printf("  sensor model alone       best %.4f s CPU (%.1f ns/pixel)\n", bench_min(t_sens, rounds),
           bench_min(t_sens, rounds) / (double)n * 1e9);
    printf("  frame / forward: best-of-%d %.4f, interleaved median %.4f (target <= 1.10)\n", rounds,
           best_cam / best_fwd, bench_interleaved_ratio(t_cam, t_fwd, rounds));
    printf("  sensor / forward: best-of-%d %.4f\n", rounds, bench_min(t_sens, rounds) / best_fwd);
    fc_sensor_destroy(sensor);
    fc_camera_close(cam);
    free(irr);
    free(raw);
    free(t_fwd);
    free(t_cam);
    free(t_sens);
    return 0;
}
