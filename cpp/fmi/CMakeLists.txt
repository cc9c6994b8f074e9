# FMI 2.0 Co-Simulation binary of the FMUs written by `flexjoint export-fmu`:
# flexjoint_fmu.so, self-contained (the C API compiled in, no dependency on
# libflexjoint), exporting only the fmi2* functions and flexjoint_fmu_describe.
# The same objects as libflexjoint (flexjoint_capi: whatever the C API grows into), compiled once.
add_library(flexjoint_fmu MODULE fmu.cpp $<TARGET_OBJECTS:flexjoint_capi>)
target_include_directories(flexjoint_fmu PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(flexjoint_fmu PRIVATE flexjoint_core flexjoint_warnings)
target_compile_definitions(flexjoint_fmu PRIVATE FLEXJOINT_BUILDING_LIBRARY EIGEN_NO_DEBUG)
set_target_properties(flexjoint_fmu PROPERTIES PREFIX "" C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT APPLE)
  target_link_options(flexjoint_fmu PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/fmu.map")
  # Every symbol resolved at link time, except under Clang's sanitizers, which leave their runtime to
  # the executable that loads the FMU.
  if(NOT (FLEXJOINT_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang"))
    target_link_options(flexjoint_fmu PRIVATE "LINKER:--no-undefined")
  endif()
  set_property(TARGET flexjoint_fmu APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fmu.map)
endif()
if(DEFINED SKBUILD)
  install(TARGETS flexjoint_fmu LIBRARY DESTINATION flexjoint/integrations/fmi_binaries)
  install(FILES include/LICENSE-FMI.txt DESTINATION flexjoint/integrations/fmi_binaries)
endif()
