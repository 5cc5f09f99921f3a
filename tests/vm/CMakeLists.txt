# SPDX-License-Identifier: MIT
# Programs the VM tier runs inside its guest (tests/vm/scenarios), built with the host build so the guest runs them
# from the shared root. Not ctest tests: they need kernel peers (gpio-sim) this machine's kernel lacks.

# The GPIO roles against gpio-sim lines, once per libgpiod generation tests/gpio built (fcgpio_v1, fcgpio_v2).
foreach(gen v1 v2)
  if(TARGET fcgpio_${gen})
    add_executable(vm_gpio_sim_roles_${gen} ${CMAKE_CURRENT_SOURCE_DIR}/gpio_sim_roles.c)
    target_link_libraries(vm_gpio_sim_roles_${gen} PRIVATE fcgpio_${gen})
    target_include_directories(vm_gpio_sim_roles_${gen} PRIVATE ${PROJECT_SOURCE_DIR}/tests/common
                               ${PROJECT_SOURCE_DIR}/protocol/include)
    filtercam_warnings(vm_gpio_sim_roles_${gen})
  endif()
endforeach()
