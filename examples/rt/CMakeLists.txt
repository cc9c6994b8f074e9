# Linux real-time loop (issue 8): fj_rt_loop, see examples/rt/README.md.
find_package(Threads REQUIRED)
add_executable(fj_rt_loop rt_loop.cpp)
target_include_directories(fj_rt_loop PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/firmware/cortex-m)
target_link_libraries(fj_rt_loop PRIVATE flexjoint flexjoint_core flexjoint_warnings Threads::Threads)
target_compile_definitions(fj_rt_loop PRIVATE EIGEN_NO_DEBUG)

# Smoke (3.5 s, no timing assertion): it runs, tracks and writes its report; the hardware preset (aof,
# the default) and the recommended ADSC.
add_test(NAME rt_loop_smoke
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fj_rt_loop> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/rt_smoke
                 -DPRESET=hardware -P ${CMAKE_CURRENT_SOURCE_DIR}/smoke.cmake)
add_test(NAME rt_loop_smoke_adsc
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fj_rt_loop> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/rt_smoke_adsc
                 -DPRESET=recommended -P ${CMAKE_CURRENT_SOURCE_DIR}/smoke.cmake)
add_test(NAME rt_loop_bad_args COMMAND fj_rt_loop --rate fast)
add_test(NAME rt_loop_bad_preset COMMAND fj_rt_loop --preset paper)
set_tests_properties(rt_loop_bad_args rt_loop_bad_preset PROPERTIES WILL_FAIL ON)
# Alone, so that no other test competes for the two cores while it runs.
set_tests_properties(rt_loop_smoke rt_loop_smoke_adsc PROPERTIES RUN_SERIAL ON)
