find_package(GTest REQUIRED)
# The suites are C++17 also where they link only the C library (test_c_api, test_ctrl_api): GCC 12
# defaults to it, Clang 14 (the ASan build of scripts/ci/harden.sh) to C++14.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
include(GoogleTest)

set(FLEXJOINT_CPP_TESTS
  test_plant test_canonical test_kfilters test_lowpass test_baselines test_adsc test_closed_loop
  test_measurement test_controller test_float_scalar test_aof)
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

# Heap handles that survive a second destroy and use after destroy (issue 25 item 11): run under the
# ASan build (ctest) and valgrind (scripts/ci/harden.sh).
find_package(Threads REQUIRED)
add_executable(test_handles test_handles.cpp)
target_link_libraries(test_handles PRIVATE flexjoint flexjoint_warnings GTest::gtest_main Threads::Threads)
gtest_discover_tests(test_handles DISCOVERY_TIMEOUT 60)

add_executable(test_ctrl_api test_ctrl_api.cpp alloc_counter.cpp)
target_link_libraries(test_ctrl_api PRIVATE flexjoint flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_ctrl_api DISCOVERY_TIMEOUT 60)
# The known-model baseline (lqg.hpp); counts allocations of its step.
add_executable(test_lqg test_lqg.cpp alloc_counter.cpp)
target_link_libraries(test_lqg PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_lqg DISCOVERY_TIMEOUT 60)
# The trajectory generator (trajectory.hpp, reference.hpp); reads data/trajectory_reference.inc
# (written by python/flexjoint/verification/trajectory.py) and counts allocations of its step.
add_executable(test_trajectory test_trajectory.cpp alloc_counter.cpp)
target_link_libraries(test_trajectory PRIVATE flexjoint_core flexjoint_warnings GTest::gtest_main)
gtest_discover_tests(test_trajectory DISCOVERY_TIMEOUT 60)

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
