# SPDX-License-Identifier: MIT
# Camera benchmarks: the simulated sensor against the forward model, V4L2 capture against memcpy (fake device).
add_executable(bench_sim_sensor bench_sim_sensor.c)
target_link_libraries(bench_sim_sensor PRIVATE filtercam filtercam_camera_sim)
filtercam_warnings(bench_sim_sensor)

add_executable(bench_v4l2_capture bench_v4l2_capture.c ${PROJECT_SOURCE_DIR}/tests/host/camera/fake_v4l2.c)
target_include_directories(bench_v4l2_capture PRIVATE ${PROJECT_SOURCE_DIR}/host/src
                           ${PROJECT_SOURCE_DIR}/tests/host/camera)
target_link_libraries(bench_v4l2_capture PRIVATE filtercam)
filtercam_warnings(bench_v4l2_capture)
