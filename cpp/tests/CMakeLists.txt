find_package(GTest REQUIRED)
# The suites are C++17 also where they link only the C library (test_c_api, test_ctrl_api): GCC 12
# defaults to it, Clang 14 (the ASan build of scripts/ci/harden.sh) to C++14.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
include(GoogleTest)

# How the test programs are built (they measure no speed; the library, the FMU and the benchmarks
# keep the build type's flags):
#  FLEXJOINT_TEST_OPTIMIZATION  compile options appended for every suite, e.g. "-O1" or "-O0" (the
#                               ASan tree of scripts/ci/harden.sh); empty: the build type's.
#  FLEXJOINT_TEST_PCH           one precompiled header for every suite: GoogleTest, Eigen and the core's
#                               headers. With Clang it also holds the template instantiations that the
#                               core's non-template classes (Controller, ClosedLoop) need: CMake's
#                               PCH_INSTANTIATE_TEMPLATES, about 25 s of CPU per suite that includes
#                               closed_loop.hpp, done once; with Ninja, -fpch-codegen compiles the header's
#                               inline functions once too, into an object every suite links (below). GCC
#                               instantiates them again in every suite (57 s each at any -O level,
#                               measured): there it saves only the parsing. Off by default, so that each
#                               suite compiles against the headers it includes (every header stays
#                               self-contained); scripts/test.sh and the ASan tree turn it on with Clang.
set(FLEXJOINT_TEST_OPTIMIZATION "" CACHE STRING "Compile options appended for the test programs, e.g. -O1")
option(FLEXJOINT_TEST_PCH "One precompiled header (GoogleTest, Eigen, the core) for every test program" OFF)
separate_arguments(_fj_test_opts UNIX_COMMAND "${FLEXJOINT_TEST_OPTIMIZATION}")
add_compile_options(${_fj_test_opts})

set(FLEXJOINT_CPP_TESTS
  test_plant test_canonical test_kfilters test_lowpass test_baselines test_adsc test_closed_loop
  test_measurement test_controller test_float_scalar test_aof test_estimator)
foreach(name IN LISTS FLEXJOINT_CPP_TESTS)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endforeach()

# The allocation guard replaces malloc/free for the whole test program.
add_executable(test_no_alloc test_no_alloc.cpp alloc_counter.cpp)
target_link_libraries(test_no_alloc PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_no_alloc DISCOVERY_TIMEOUT 60)

add_executable(test_c_api test_c_api.cpp alloc_counter.cpp)
target_link_libraries(test_c_api PRIVATE flexjoint flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_c_api DISCOVERY_TIMEOUT 60)

# The key table, the key-value access, the struct sizes and headers (the C library, and the C++
# core's SimConfig for the defaults).
add_executable(test_config_keys test_config_keys.cpp)
target_link_libraries(test_config_keys PRIVATE flexjoint flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_config_keys DISCOVERY_TIMEOUT 60)
# The presets (fj_config_preset, presets.def): each configures a controller and a simulation; the
# refusals; an older caller's struct.
add_executable(test_presets test_presets.cpp)
target_link_libraries(test_presets PRIVATE flexjoint flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_presets DISCOVERY_TIMEOUT 60)

# The controller handle's in-place configuration read against the simulator's (c_api_config.cpp,
# compiled in: its internal functions are not exported by the library).
add_executable(test_capi_setup test_capi_setup.cpp ${PROJECT_SOURCE_DIR}/cpp/src/c_api_config.cpp)
target_link_libraries(test_capi_setup PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_capi_setup DISCOVERY_TIMEOUT 60)

# Heap handles that survive a second destroy and use after destroy (issue 25 item 11): run under the
# ASan build (ctest) and valgrind (scripts/ci/harden.sh).
find_package(Threads REQUIRED)
add_executable(test_handles test_handles.cpp)
target_link_libraries(test_handles PRIVATE flexjoint flexjoint_warnings GTest::gtest_main Threads::Threads)
gtest_discover_tests(test_handles DISCOVERY_TIMEOUT 60)

add_executable(test_ctrl_api test_ctrl_api.cpp alloc_counter.cpp)
target_link_libraries(test_ctrl_api PRIVATE flexjoint flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_ctrl_api DISCOVERY_TIMEOUT 60)
# fj_ctrl_export / fj_ctrl_init_exported (export.hpp): bit-identical steps per kind, refusals, no heap.
add_executable(test_export test_export.cpp alloc_counter.cpp)
target_link_libraries(test_export PRIVATE flexjoint flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_export DISCOVERY_TIMEOUT 60)
# The known-model baseline (lqg.hpp); counts allocations of its step.
add_executable(test_lqg test_lqg.cpp alloc_counter.cpp)
target_link_libraries(test_lqg PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_lqg DISCOVERY_TIMEOUT 60)
# The trajectory generator (trajectory.hpp, reference.hpp); reads data/trajectory_reference.inc
# (written by python/tests/verification/trajectory.py) and counts allocations of its step.
add_executable(test_trajectory test_trajectory.cpp alloc_counter.cpp)
target_link_libraries(test_trajectory PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_trajectory DISCOVERY_TIMEOUT 60)
# The trajectory generator's C API (fj_traj_*), against the C++ generator; counts allocations.
add_executable(test_traj_api test_traj_api.cpp alloc_counter.cpp)
target_link_libraries(test_traj_api PRIVATE flexjoint flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_traj_api DISCOVERY_TIMEOUT 60)

# The dob controller (dob.hpp): the NumPy reference's runs (data/dob_reference.inc) and an
# allocation count of its loop.
add_executable(test_dob test_dob.cpp alloc_counter.cpp)
target_link_libraries(test_dob PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_dob DISCOVERY_TIMEOUT 60)
# The measurement harness of the dob controller (tools/eval_dob.py; not a test). Built with the
# benchmarks (FLEXJOINT_BUILD_BENCH: scripts/test.sh --full, so CI compiles it with warnings as errors);
# otherwise on demand (--target dob_eval): 74 s of the fast command's cold build at -O2.
if(FLEXJOINT_BUILD_BENCH)
  add_executable(dob_eval dob_eval.cpp)
else()
  add_executable(dob_eval EXCLUDE_FROM_ALL dob_eval.cpp)
endif()
target_link_libraries(dob_eval PRIVATE flexjoint_core flexjoint_warnings)
# It measures, so it is optimized whatever FLEXJOINT_TEST_OPTIMIZATION says (the last -O wins).
target_compile_options(dob_eval PRIVATE -O2)

# The ABI test: a C consumer built against the 8.0 header (cpp/tests/abi/flexjoint_8_0.h, the header
# as released, kept unchanged) runs against the library of the tree; from 8.1 on it proves that an
# older caller still works (docs/interop.md, "The C ABI").
add_executable(abi_consumer_8_0 abi/consumer_8_0.c)
target_include_directories(abi_consumer_8_0 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/abi)
target_link_libraries(abi_consumer_8_0 PRIVATE flexjoint m)
set_target_properties(abi_consumer_8_0 PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(abi_consumer_8_0 PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${FLEXJOINT_WERROR}>:-Werror>)
endif()
if(FLEXJOINT_SANITIZE AND CMAKE_C_COMPILER_ID MATCHES "Clang")
  set_target_properties(abi_consumer_8_0 PROPERTIES LINKER_LANGUAGE CXX)
endif()
add_test(NAME abi_consumer_8_0 COMMAND abi_consumer_8_0)
set_tests_properties(abi_consumer_8_0 PROPERTIES PASS_REGULAR_EXPRESSION "abi 8.0 consumer: ok")

if(FLEXJOINT_TEST_PCH)
  # The header's owner: an empty translation unit, so that the PCH's own flags (-fpch-codegen) touch no
  # suite. Every suite reuses the header (the same usage requirements, so that it fits).
  set(_fj_pch_owner_src ${CMAKE_CURRENT_BINARY_DIR}/fj_test_pch_owner.cpp)
  if(NOT EXISTS ${_fj_pch_owner_src})
    file(WRITE ${_fj_pch_owner_src} "// owner of the test programs' precompiled header (cpp/tests/CMakeLists.txt)\n")
  endif()
  add_library(flexjoint_test_pch OBJECT ${_fj_pch_owner_src})
  target_link_libraries(flexjoint_test_pch PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
  target_precompile_headers(flexjoint_test_pch PRIVATE
    <cmath> <cstdio> <cstring> <limits> <random> <string> <vector> <gtest/gtest.h>
    <Eigen/Core> <Eigen/LU> <Eigen/Eigenvalues> <unsupported/Eigen/MatrixFunctions>
    "${PROJECT_SOURCE_DIR}/cpp/include/flexjoint/flexjoint.hpp"
    "${PROJECT_SOURCE_DIR}/cpp/include/flexjoint/aof.hpp"
    "${PROJECT_SOURCE_DIR}/cpp/include/flexjoint/expm.hpp"
    "${PROJECT_SOURCE_DIR}/cpp/include/flexjoint/measurement.hpp")
  set(_fj_pch_object "")
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang" AND CMAKE_GENERATOR MATCHES "Ninja")
    # Clang's -fpch-codegen: the inline functions and instantiations the header holds are compiled once,
    # into an object of the header that every suite links, instead of once per suite (test_baselines.cpp
    # at -O0: 18 s -> 4 s of CPU; the header's object 25 s once).
    target_compile_options(flexjoint_test_pch PRIVATE -fpch-codegen -Wno-unused-command-line-argument)
    set(_fj_pch_file ${CMAKE_CURRENT_BINARY_DIR}/CMakeFiles/flexjoint_test_pch.dir/cmake_pch.hxx.pch)
    set(_fj_pch_object ${CMAKE_CURRENT_BINARY_DIR}/fj_test_pch.o)
    string(TOUPPER "${CMAKE_BUILD_TYPE}" _fj_bt)
    separate_arguments(_fj_cg_flags UNIX_COMMAND "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_fj_bt}}")
    get_directory_property(_fj_dir_opts COMPILE_OPTIONS)  # sanitizers and FLEXJOINT_TEST_OPTIMIZATION
    add_custom_command(OUTPUT ${_fj_pch_object}
      COMMAND ${CMAKE_CXX_COMPILER} ${_fj_cg_flags} ${_fj_dir_opts} -Wno-unused-command-line-argument -c ${_fj_pch_file}
              -o ${_fj_pch_object}
      DEPENDS flexjoint_test_pch ${_fj_pch_file}
      COMMENT "Compiling the test programs' precompiled header into its object (-fpch-codegen)" VERBATIM)
    add_custom_target(flexjoint_test_pch_object DEPENDS ${_fj_pch_object})
  endif()
  foreach(_t IN LISTS FLEXJOINT_CPP_TESTS ITEMS test_no_alloc test_c_api test_ctrl_api test_export test_lqg test_trajectory test_traj_api test_dob
                          test_config_keys test_handles)
    target_link_libraries(${_t} PRIVATE flexjoint_core)
    target_precompile_headers(${_t} REUSE_FROM flexjoint_test_pch)
    if(_fj_pch_object)
      add_dependencies(${_t} flexjoint_test_pch_object)
      target_link_libraries(${_t} PRIVATE ${_fj_pch_object})
    endif()
  endforeach()
endif()
