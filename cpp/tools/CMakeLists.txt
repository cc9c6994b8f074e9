# The generator of the C header's generated blocks (the enums, the fj_config members, the output
# structs) from the .def lists. ctest header_fresh fails when the checked-in header is stale;
# `cmake --build BUILD --target fj_regenerate_header` rewrites it (the only target that writes into
# the source tree, and only when asked).
add_executable(fj_gen_header gen_header.cpp)
target_include_directories(fj_gen_header PRIVATE ${PROJECT_SOURCE_DIR}/cpp/include)
target_compile_features(fj_gen_header PRIVATE cxx_std_17)
target_link_libraries(fj_gen_header PRIVATE flexjoint_warnings)
set(_fj_header ${PROJECT_SOURCE_DIR}/cpp/include/flexjoint/c/flexjoint.h)
add_test(NAME header_fresh COMMAND fj_gen_header --check ${_fj_header})
add_custom_target(fj_regenerate_header COMMAND fj_gen_header --write ${_fj_header}
  COMMENT "Regenerating the generated blocks of cpp/include/flexjoint/c/flexjoint.h" VERBATIM)
