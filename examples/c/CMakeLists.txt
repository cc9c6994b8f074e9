add_executable(fj_example_loop loop.c)
target_link_libraries(fj_example_loop PRIVATE flexjoint)
set_target_properties(fj_example_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(fj_example_loop PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${FLEXJOINT_WERROR}>:-Werror>)
endif()
target_link_libraries(fj_example_loop PRIVATE m)
add_test(NAME example_c_loop COMMAND fj_example_loop)
set_tests_properties(example_c_loop PROPERTIES PASS_REGULAR_EXPRESSION "final tracking error")

# The controller alone in a firmware-style loop (static buffer, own plant model).
add_executable(fj_example_firmware firmware.c)
target_link_libraries(fj_example_firmware PRIVATE flexjoint m)
set_target_properties(fj_example_firmware PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(fj_example_firmware PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${FLEXJOINT_WERROR}>:-Werror>)
endif()
# exit 0 = tracks within 0.01 rad over 8..10 s, no fault, every bad reading rejected: the hardware
# preset (aof, the default) and the recommended ADSC
add_test(NAME example_c_firmware COMMAND fj_example_firmware)
add_test(NAME example_c_firmware_adsc COMMAND fj_example_firmware --preset recommended)
add_test(NAME example_c_firmware_bad_preset COMMAND fj_example_firmware --preset paper)
set_tests_properties(example_c_firmware_bad_preset PROPERTIES WILL_FAIL ON)

# Under Clang's UBSan the C++ library needs the C++ part of the sanitizer runtime
# (__ubsan_handle_function_type_mismatch_v1), which only the C++ driver links.
if(FLEXJOINT_SANITIZE AND CMAKE_C_COMPILER_ID MATCHES "Clang")
  set_target_properties(fj_example_loop fj_example_firmware PROPERTIES LINKER_LANGUAGE CXX)
endif()
