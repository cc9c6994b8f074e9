# Benchmarks (FLEXJOINT_BUILD_BENCH=ON): Google Benchmark microbenchmarks and
# the jitter / allocation harness. See bench/RESULTS.md; `python -m flexjoint
# bench` runs both and the Python comparisons.
find_package(benchmark REQUIRED)

# How the benchmarks were built, embedded in their JSON.
if(CMAKE_BUILD_TYPE)
  string(TOUPPER "${CMAKE_BUILD_TYPE}" _fj_bt)
  set(FJ_BENCH_BUILD_TYPE "${CMAKE_BUILD_TYPE}")
  set(FJ_BENCH_CXX_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_fj_bt}}")
else()
  set(FJ_BENCH_BUILD_TYPE "none")
  set(FJ_BENCH_CXX_FLAGS "${CMAKE_CXX_FLAGS}")
endif()
string(STRIP "${FJ_BENCH_CXX_FLAGS}" FJ_BENCH_CXX_FLAGS)
configure_file(build_info.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/fj_bench_build_info.hpp @ONLY)

add_executable(fj_bench_micro bench_micro.cpp)
target_include_directories(fj_bench_micro PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/cpp/tests)
# flexjoint_core: the header library; flexjoint: the C API (fj_sim_run benchmark).
target_link_libraries(fj_bench_micro PRIVATE flexjoint_core flexjoint flexjoint_warnings benchmark::benchmark)

# The library's 20 s run against the hand-written loop as paired per-round ratios.
add_executable(fj_bench_ratio bench_ratio.cpp)
target_link_libraries(fj_bench_ratio PRIVATE flexjoint_core flexjoint flexjoint_warnings)

# The allocation counter of the tests replaces malloc/new for this program.
add_executable(fj_bench_jitter bench_jitter.cpp ${PROJECT_SOURCE_DIR}/cpp/tests/alloc_counter.cpp)
target_include_directories(fj_bench_jitter PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/cpp/tests)
target_link_libraries(fj_bench_jitter PRIVATE flexjoint_core flexjoint_warnings)

# The paired before/after comparison: before_after.sh compiles before_after/
# against an older revision's headers; built here against the working tree on
# both sides, so that it cannot rot.
foreach(side before after)
  add_library(fj_ba_${side} OBJECT before_after/side.cpp)
  target_compile_definitions(fj_ba_${side} PRIVATE FJ_SIDE=${side})
  target_include_directories(fj_ba_${side} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fj_ba_${side} PRIVATE flexjoint_core flexjoint_warnings)
endforeach()
target_compile_definitions(fj_ba_before PRIVATE flexjoint=flexjoint_before fjbench=fjbench_before)
add_executable(fj_bench_before_after before_after/main.cpp $<TARGET_OBJECTS:fj_ba_before>
                                     $<TARGET_OBJECTS:fj_ba_after>)
target_link_libraries(fj_bench_before_after PRIVATE flexjoint_warnings)

# Smoke tests: each benchmark runs briefly so that none can rot. No timing
# assertion; the jitter smoke asserts zero heap allocations (a correctness
# property of the loop).
if(FLEXJOINT_BUILD_TESTS)
  # Google Benchmark 1.7 takes --benchmark_min_time in seconds as a plain number.
  add_test(NAME bench_micro_smoke COMMAND fj_bench_micro --benchmark_min_time=0.001)
  add_test(NAME bench_jitter_smoke
           COMMAND fj_bench_jitter --samples 2000 --warmup 100 --controller all --assert-no-alloc
                   --json ${CMAKE_CURRENT_BINARY_DIR}/jitter_smoke.json)
  set_tests_properties(bench_jitter_smoke PROPERTIES PASS_REGULAR_EXPRESSION "p99\\.9")
  add_test(NAME bench_before_after_smoke COMMAND fj_bench_before_after --rounds 2 --block 200)
  set_tests_properties(bench_before_after_smoke PROPERTIES PASS_REGULAR_EXPRESSION "closed_loop_adsc"
                                                           FAIL_REGULAR_EXPRESSION " NO\n")
endif()
