find_package(GTest REQUIRED)
include(GoogleTest)

set(FLEXJOINT_CPP_TESTS
  test_plant test_canonical test_kfilters test_lowpass test_baselines test_adsc test_closed_loop
  test_measurement test_controller test_float_scalar)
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
