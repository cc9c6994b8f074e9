# flexjoint firmware test (issue 8): the float ADSC on a Cortex-M4F in QEMU
# (mps2-an386) and the same loop on the host.
#
# Cross build (standalone project, see docs/cortex-m.md):
#   cmake -S firmware/cortex-m -B build/cortex-m -G Ninja \
#     -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m4f.cmake
#   cmake --build build/cortex-m      -> fj_fw_cortex_m4f.elf (+ .map, .su files)
# Host build: added by the top-level CMakeLists (fj_fw_host, ctest firmware_float_vs_double).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.18)
  project(flexjoint_firmware LANGUAGES C CXX)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(FJ_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
else()
  set(FJ_ROOT ${PROJECT_SOURCE_DIR})
endif()

# Eigen is header-only: the host's headers serve the cross build too.
find_path(FJ_EIGEN_INCLUDE_DIR Eigen/Core PATHS /usr/include/eigen3 /usr/local/include/eigen3
          PATH_SUFFIXES eigen3 NO_CMAKE_FIND_ROOT_PATH)
if(NOT FJ_EIGEN_INCLUDE_DIR)
  message(FATAL_ERROR "Eigen 3 headers not found (apt install libeigen3-dev)")
endif()

set(FJ_FW_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion -Wold-style-cast -Wcast-align -Wnull-dereference
    -Wformat=2)
if(FLEXJOINT_WERROR)
  list(APPEND FJ_FW_WARNINGS -Werror)
endif()

function(fj_fw_target name)
  target_include_directories(${name} PRIVATE ${FJ_ROOT}/cpp/include ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  target_include_directories(${name} SYSTEM PRIVATE ${FJ_EIGEN_INCLUDE_DIR})
  target_compile_features(${name} PRIVATE cxx_std_17)
  target_compile_definitions(${name} PRIVATE EIGEN_NO_DEBUG)
  target_compile_options(${name} PRIVATE ${FJ_FW_WARNINGS})
endfunction()

if(CMAKE_CROSSCOMPILING)
  # ---- the Cortex-M4F image ----
  set(FJ_LD ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
  add_executable(fj_fw_cortex_m4f fw_main.cpp startup.cpp tiny_printf.cpp)
  fj_fw_target(fj_fw_cortex_m4f)
  # Eigen: no malloc-based paths, no asserts, no static alignment checks needed.
  target_compile_definitions(fj_fw_cortex_m4f PRIVATE EIGEN_NO_MALLOC EIGEN_DONT_VECTORIZE EIGEN_GEMM_TO_COEFFBASED_THRESHOLD=64)
  set_target_properties(fj_fw_cortex_m4f PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${FJ_LD})
  target_link_options(fj_fw_cortex_m4f PRIVATE -nostartfiles --specs=nano.specs -T${FJ_LD}
                      -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/fj_fw_cortex_m4f.map -Wl,--print-memory-usage)
  target_link_libraries(fj_fw_cortex_m4f PRIVATE m)
  add_custom_command(TARGET fj_fw_cortex_m4f POST_BUILD
                     COMMAND ${CMAKE_SIZE} $<TARGET_FILE:fj_fw_cortex_m4f>
                     VERBATIM)
else()
  # ---- the same loop on the host, double and float ----
  add_executable(fj_fw_host fw_host.cpp)
  fj_fw_target(fj_fw_host)
  add_executable(fj_fw_compare fw_compare_test.cpp)
  fj_fw_target(fj_fw_compare)
  if(FLEXJOINT_BUILD_TESTS OR CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
    add_test(NAME firmware_float_vs_double COMMAND fj_fw_compare)
    set_tests_properties(firmware_float_vs_double PROPERTIES PASS_REGULAR_EXPRESSION "^.*PASS")
    add_test(NAME firmware_host_float COMMAND fj_fw_host --scalar float)
    add_test(NAME firmware_host_bad_args COMMAND fj_fw_host --scalar half)
    set_tests_properties(firmware_host_bad_args PROPERTIES WILL_FAIL ON)
  endif()
endif()
