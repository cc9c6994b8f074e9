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
