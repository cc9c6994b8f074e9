cmake_minimum_required(VERSION 3.18)
project(flexjoint VERSION 0.1.0 LANGUAGES C CXX)

# Standalone build: the library, tests, example and (optionally) benchmarks.
# Under scikit-build-core (pip install .) only the shared library is built and
# installed inside the Python package.
# Tests are on by default only for the top-level standalone build (not under
# pip, not as a consumer's add_subdirectory/FetchContent).
if(DEFINED SKBUILD OR NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(_fj_default_extras OFF)
else()
  set(_fj_default_extras ON)
endif()
option(FLEXJOINT_BUILD_TESTS "Build the GoogleTest suite and the C example" ${_fj_default_extras})
# With the tests: the host programs of the Cortex-M firmware loop and the Linux real-time loop, with
# their ctest cases (scripts/test.sh turns both off; scripts/test.sh --full builds them).
option(FLEXJOINT_BUILD_FIRMWARE_HOST "Build the firmware loop's host programs (firmware/cortex-m) with the tests" ON)
option(FLEXJOINT_BUILD_RT_LOOP "Build the Linux real-time loop (examples/rt) with the tests" ON)
option(FLEXJOINT_BUILD_BENCH "Build the Google Benchmark programs" OFF)
option(FLEXJOINT_WERROR "Treat warnings as errors" OFF)
set(FLEXJOINT_SANITIZE "" CACHE STRING "Sanitizers for tests and library, e.g. address,undefined")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(FLEXJOINT_SANITIZE)
  add_compile_options(-fsanitize=${FLEXJOINT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${FLEXJOINT_SANITIZE})
endif()

# ---- the header library ----------------------------------------------------
add_library(flexjoint_core INTERFACE)
add_library(flexjoint::core ALIAS flexjoint_core)
set_target_properties(flexjoint_core PROPERTIES EXPORT_NAME core)
target_include_directories(flexjoint_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(flexjoint_core INTERFACE cxx_std_17)
target_link_libraries(flexjoint_core INTERFACE Eigen3::Eigen)

add_library(flexjoint_warnings INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(flexjoint_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion
    -Wformat=2 -Wimplicit-fallthrough)
  if(FLEXJOINT_WERROR)
    target_compile_options(flexjoint_warnings INTERFACE -Werror)
  endif()
endif()

# ---- the C API shared library ---------------------------------------------
# The C API's translation units, compiled once for both binaries that carry them: libflexjoint and
# the FMU (cpp/fmi; its copy of the C API is compiled in, with the same definitions and visibility).
# Split by handle (cpp/src/c_api_internal.hpp lists the units).
add_library(flexjoint_capi OBJECT cpp/src/c_api_config.cpp cpp/src/c_api_sim.cpp cpp/src/c_api_ctrl.cpp
  cpp/src/c_api_misc.cpp cpp/src/c_api_handles.cpp cpp/src/c_api_traj.cpp cpp/src/c_api_plant.cpp)
target_link_libraries(flexjoint_capi PRIVATE flexjoint_core flexjoint_warnings)
# The two units that hold the controller (fj_sim's closed loop, fj_ctrl) are compiled as one: each
# instantiates and optimizes the whole controller stack (about 80 s of CPU at -O3 each, 110 s together);
# the other units include no controller (c_api_internal.hpp) and stay apart.
set_target_properties(flexjoint_capi PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(cpp/src/c_api_sim.cpp cpp/src/c_api_ctrl.cpp PROPERTIES UNITY_GROUP controller)
target_compile_definitions(flexjoint_capi PRIVATE FLEXJOINT_BUILDING_LIBRARY EIGEN_NO_DEBUG)
set_target_properties(flexjoint_capi PROPERTIES POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
add_library(flexjoint SHARED $<TARGET_OBJECTS:flexjoint_capi>)
add_library(flexjoint::c ALIAS flexjoint)
add_library(flexjoint::flexjoint ALIAS flexjoint)
# SOVERSION = FJ_ABI_VERSION of the C header (one source of truth): the SONAME
# changes exactly when the C ABI does.
file(STRINGS cpp/include/flexjoint/c/flexjoint.h _fj_abi_line REGEX "^#define FJ_ABI_VERSION [0-9]+")
string(REGEX REPLACE "^#define FJ_ABI_VERSION ([0-9]+).*" "\\1" FLEXJOINT_SOVERSION "${_fj_abi_line}")
target_link_libraries(flexjoint PRIVATE flexjoint_core flexjoint_warnings)
target_include_directories(flexjoint PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_compile_definitions(flexjoint PRIVATE FLEXJOINT_BUILDING_LIBRARY EIGEN_NO_DEBUG)
set_target_properties(flexjoint PROPERTIES
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${FLEXJOINT_SOVERSION} EXPORT_NAME flexjoint)

if(DEFINED SKBUILD)
  # Inside the wheel: one file flexjoint/libflexjoint.so.<SOVERSION> (its
  # SONAME; a wheel cannot hold symlinks) and the headers in flexjoint/include.
  set_target_properties(flexjoint PROPERTIES VERSION ${FLEXJOINT_SOVERSION})
  install(TARGETS flexjoint LIBRARY DESTINATION flexjoint NAMELINK_SKIP RUNTIME DESTINATION flexjoint)
  install(DIRECTORY cpp/include/ DESTINATION flexjoint/include)
else()
  include(cmake/flexjointInstall.cmake)
endif()

# The FMU binary: built for pip and the standalone build, not for consumers
# that add flexjoint as a subproject (they can turn it on).
if(DEFINED SKBUILD OR CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(_fj_default_fmu ON)
else()
  set(_fj_default_fmu OFF)
endif()
option(FLEXJOINT_BUILD_FMU "Build the FMI 2.0 Co-Simulation binary (flexjoint export-fmu)" ${_fj_default_fmu})
if(FLEXJOINT_BUILD_FMU)
  add_subdirectory(cpp/fmi)
endif()

# ---- tests, example, benchmarks -------------------------------------------
if(FLEXJOINT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp/tools)  # the C header's generator and its freshness test
  add_subdirectory(cpp/tests)
  add_subdirectory(examples/c)
  if(FLEXJOINT_BUILD_FIRMWARE_HOST)
    add_subdirectory(firmware/cortex-m)  # host build of the Cortex-M firmware loop (issue 8)
  endif()
  if(FLEXJOINT_BUILD_RT_LOOP)
    add_subdirectory(examples/rt)  # Linux real-time loop (issue 8)
  endif()
endif()
if(FLEXJOINT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
