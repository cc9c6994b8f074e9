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
  # ---- the float lqg (LqgT<float>), not in the default target: docs/cortex-m.md ----
  add_executable(fj_fw_lqg_float EXCLUDE_FROM_ALL fw_lqg_float_main.cpp startup.cpp tiny_printf.cpp)
  fj_fw_target(fj_fw_lqg_float)
  target_compile_definitions(fj_fw_lqg_float PRIVATE EIGEN_NO_MALLOC EIGEN_DONT_VECTORIZE EIGEN_GEMM_TO_COEFFBASED_THRESHOLD=64)
  set_target_properties(fj_fw_lqg_float PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${FJ_LD})
  target_link_options(fj_fw_lqg_float PRIVATE -nostartfiles --specs=nano.specs -T${FJ_LD}
                      -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/fj_fw_lqg_float.map)
  target_link_libraries(fj_fw_lqg_float PRIVATE m)
  # ---- one image per controller kind (issue 23 item 3): the link-time heap check ----
  # fj_fw_kind_<kind>.elf configures and steps that kind alone (fw_kind_main.cpp, double);
  # scripts/ci/fw_link_check.sh checks its symbols and runs it. FJ_FW_LINK_KINDS: the kinds built.
  set(FJ_FW_LINK_KINDS "backstepping;dsc;adsc;aof;lqg;dob" CACHE STRING "Controller kinds of the per-kind link-check images")
  set(_fj_adapter_backstepping BacksteppingKind)
  set(_fj_adapter_dsc DscKind)
  set(_fj_adapter_adsc AdscKind)
  set(_fj_adapter_aof AofKind)
  set(_fj_adapter_lqg LqgKind)
  set(_fj_adapter_dob DobKind)
  foreach(kind IN LISTS FJ_FW_LINK_KINDS)
    if(NOT DEFINED _fj_adapter_${kind})
      message(FATAL_ERROR "FJ_FW_LINK_KINDS: unknown kind '${kind}' (backstepping, dsc, adsc, aof, lqg, dob)")
    endif()
    set(t fj_fw_kind_${kind})
    add_executable(${t} fw_kind_main.cpp startup.cpp tiny_printf.cpp)
    fj_fw_target(${t})
    target_compile_definitions(${t} PRIVATE EIGEN_NO_MALLOC EIGEN_DONT_VECTORIZE EIGEN_GEMM_TO_COEFFBASED_THRESHOLD=64
                               FJ_FW_KIND=${_fj_adapter_${kind}} FJ_FW_KIND_NAME="${kind}")
    set_target_properties(${t} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${FJ_LD})
    target_link_options(${t} PRIVATE -nostartfiles --specs=nano.specs -T${FJ_LD}
                        -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${t}.map)
    target_link_libraries(${t} PRIVATE m)
  endforeach()

  # ---- the C library for bare metal (flexjoint::firmware, cmake/flexjointFirmware.cmake) ----
  # FLEXJOINT_FIRMWARE_KINDS: the kinds compiled into flexjoint_firmware. For the per-kind sizes and
  # the link check, fj_fw_capi_<kind>.elf links a library with that kind alone (fw_capi_main.c, C99).
  include(${FJ_ROOT}/cmake/flexjointFirmware.cmake)
  set(FLEXJOINT_FIRMWARE_KINDS "${FLEXJOINT_FIRMWARE_ALL_KINDS}" CACHE STRING "Controller kinds compiled into flexjoint::firmware")
  flexjoint_add_firmware_common(flexjoint_firmware_common ROOT ${FJ_ROOT} EIGEN ${FJ_EIGEN_INCLUDE_DIR})
  target_compile_options(flexjoint_firmware_common PRIVATE ${FJ_FW_WARNINGS})
  flexjoint_add_firmware_library(flexjoint_firmware ROOT ${FJ_ROOT} EIGEN ${FJ_EIGEN_INCLUDE_DIR}
                                 KINDS ${FLEXJOINT_FIRMWARE_KINDS} COMMON flexjoint_firmware_common)
  target_compile_options(flexjoint_firmware PRIVATE ${FJ_FW_WARNINGS})
  add_library(flexjoint::firmware ALIAS flexjoint_firmware)
  foreach(kind IN LISTS FJ_FW_LINK_KINDS)
    flexjoint_add_firmware_library(flexjoint_firmware_${kind} ROOT ${FJ_ROOT} EIGEN ${FJ_EIGEN_INCLUDE_DIR}
                                   KINDS ${kind} COMMON flexjoint_firmware_common)
    target_compile_options(flexjoint_firmware_${kind} PRIVATE ${FJ_FW_WARNINGS})
    set(t fj_fw_capi_${kind})
    add_executable(${t} fw_capi_main.c startup.cpp tiny_printf.cpp)
    target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${t} PRIVATE FJ_FW_KIND_NAME="${kind}")
    set_target_properties(${t} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${FJ_LD} C_STANDARD 99 C_STANDARD_REQUIRED ON)
    target_compile_options(${t} PRIVATE $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic>
                           $<$<COMPILE_LANGUAGE:CXX>:${FJ_FW_WARNINGS}>)
    target_compile_features(${t} PRIVATE cxx_std_17)
    target_link_options(${t} PRIVATE -nostartfiles --specs=nano.specs -T${FJ_LD}
                        -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${t}.map)
    target_link_libraries(${t} PRIVATE flexjoint_firmware_${kind} m)
  endforeach()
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
