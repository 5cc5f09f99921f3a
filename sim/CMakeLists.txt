# SPDX-License-Identifier: MIT
# Simulator: the unchanged firmware core (fwcore) on a simulated HAL. Library fcsim (in-process API), fcsim_wire (the
# daemon's socket protocol and client), daemon filtercam-sim, libfcsimclient.so (the socket client alone, for the
# umockdev bridge's ctypes) and fcsim_harness (the three paths to a simulated controller, for tests and benches).
add_library(fcsim STATIC
  src/sim.c
  src/board.c
  src/board_io.c
  src/board_run.c
  src/board_faults.c
  src/hal_sim.c
  src/vclock.c
  src/motor.c
  src/limit_switch.c
  src/flash_file.c
  src/link_faults.c
  src/byte_fifo.c
  src/sim_dcd.c
  src/trigger_log.c
  src/fault_spec.c
  src/sim_prng.c
)
target_include_directories(fcsim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fcsim PUBLIC fcproto fcresult fcsim_wire Threads::Threads PRIVATE fwcore fcusbd m)
filtercam_warnings(fcsim)

# fcsim_wire: the socket protocol of the filtercam-sim daemon (sim/SOCKET.md), its framing and its client; what
# libfiltercam's socket transport needs, without the simulator itself.
add_library(fcsim_wire STATIC src/client.c src/sockwire.c)
target_include_directories(fcsim_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fcsim_wire PUBLIC fcresult Threads::Threads)
set_target_properties(fcsim_wire PROPERTIES C_VISIBILITY_PRESET hidden)  # internal to libfiltercam.so
filtercam_warnings(fcsim_wire)

add_executable(filtercam-sim
  daemon/main.c
  daemon/args.c
  daemon/listener.c
  daemon/loop.c
  daemon/server.c
)
target_include_directories(filtercam-sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/daemon)
target_link_libraries(filtercam-sim PRIVATE fcsim)
filtercam_warnings(filtercam-sim)

# Loaded by Debian's /usr/bin/python3 through ctypes, so never instrumented: a sanitizer runtime cannot be loaded
# into an uninstrumented interpreter.
add_library(fcsim_client SHARED src/client.c src/sockwire.c)
set_target_properties(fcsim_client PROPERTIES OUTPUT_NAME fcsimclient C_VISIBILITY_PRESET default)
target_include_directories(fcsim_client PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src
                           $<TARGET_PROPERTY:fcresult,INTERFACE_INCLUDE_DIRECTORIES>
                           $<TARGET_PROPERTY:fcproto,INTERFACE_INCLUDE_DIRECTORIES>)
# The result table (fc_result_name, used by fcsim_client.py to map codes by name) and the protocol table behind it,
# compiled again without sanitizers: this library is loaded into Debian's python3.
get_target_property(fcsim_client_table_src fcresult SOURCES)
get_target_property(fcsim_client_table_dir fcresult SOURCE_DIR)
get_target_property(fcsim_client_proto_src fcproto SOURCES)
get_target_property(fcsim_client_proto_dir fcproto SOURCE_DIR)
list(TRANSFORM fcsim_client_table_src PREPEND ${fcsim_client_table_dir}/)
list(TRANSFORM fcsim_client_proto_src PREPEND ${fcsim_client_proto_dir}/)
target_sources(fcsim_client PRIVATE ${fcsim_client_table_src} ${fcsim_client_proto_src})
target_link_libraries(fcsim_client PRIVATE Threads::Threads)
target_compile_options(fcsim_client PRIVATE -fno-sanitize=all)
target_link_options(fcsim_client PRIVATE -fno-sanitize=all)
filtercam_warnings(fcsim_client)

# The wheel carries the daemon (for `filtercam sim`) and the umockdev harness next to the package.
add_subdirectory(harness)

install(TARGETS filtercam-sim RUNTIME DESTINATION filtercam/_sim)
install(TARGETS fcsim_client LIBRARY DESTINATION filtercam/_sim)
install(FILES umockdev/run.py umockdev/bridge.py umockdev/fcsim_client.py DESTINATION filtercam/_sim/umockdev)

# The firmware's USB stack on Linux raw_gadget (a real host stack as peer: the VM tier, tests/vm).
include(CheckIncludeFile)
check_include_file(linux/usb/raw_gadget.h FC_HAVE_RAW_GADGET)
if(FC_HAVE_RAW_GADGET)
  add_executable(filtercam-sim-gadget gadget/main.c gadget/dcd_raw_gadget.c gadget/camera_feed.c)
  # filtercam_camera_sim: the simulated camera of the host library, wired here to the rig's trigger (--camera)
  target_link_libraries(filtercam-sim-gadget PRIVATE fcsim fcusbd filtercam_camera_sim Threads::Threads)
  filtercam_warnings(filtercam-sim-gadget)
endif()
