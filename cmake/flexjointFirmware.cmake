# flexjoint::firmware (issue 23 item 3): the C API (flexjoint.h) as a static library for bare metal.
# Compiled with -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit and FLEXJOINT_FIRMWARE:
#  - the controller component fj_ctrl_* (in caller memory: fj_ctrl_size / fj_ctrl_init), fj_traj_*,
#    fj_config_* and the status, flag, version and canonical-form functions (c_api_config, c_api_ctrl,
#    c_api_traj, c_api_misc);
#  - no heap: fj_ctrl_create / fj_traj_create return FJ_ERR_ALLOCATION ("... has no heap: use
#    fj_ctrl_init"), there is no handle table (c_api_handles.cpp's firmware variant) and no fj_sim_* /
#    fj_plant_* (the simulator: c_api_sim, c_api_plant are not in it);
#  - only the controller kinds listed in `kinds` are compiled in (FJ_WITH_KIND_<KIND> = 0 for the
#    others: configure refuses them with FJ_ERR_BAD_KIND, "... not compiled into this library").
# Eigen: EIGEN_NO_MALLOC, and EIGEN_GEMM_TO_COEFFBASED_THRESHOLD=64 (the blocked product references
# malloc; the 15 x 15 products of the aof stay coefficient-based). The application supplies snprintf /
# vsnprintf without a heap (newlib's allocates for %g; the firmware test programs use
# firmware/cortex-m/tiny_printf.cpp) and libm.
#
#   flexjoint_add_firmware_library(<target> ROOT <flexjoint source dir> KINDS <kind>... [EIGEN <dir>]
#                                  [COMMON <object library>])
# Only c_api_ctrl.cpp depends on the kinds: the other units can be one OBJECT library (COMMON, made by
# flexjoint_add_firmware_common) that several libraries with different kinds share.
set(FLEXJOINT_FIRMWARE_ALL_KINDS backstepping dsc adsc aof lqg dob)

function(_flexjoint_firmware_flags name root eigen)
  target_include_directories(${name} PUBLIC ${root}/cpp/include)
  if(eigen)
    target_include_directories(${name} SYSTEM PRIVATE ${eigen})
  endif()
  target_compile_features(${name} PRIVATE cxx_std_17)
  target_compile_definitions(${name} PRIVATE FLEXJOINT_FIRMWARE FLEXJOINT_BUILDING_LIBRARY EIGEN_NO_DEBUG
                             EIGEN_NO_MALLOC EIGEN_DONT_VECTORIZE EIGEN_GEMM_TO_COEFFBASED_THRESHOLD=64)
  target_compile_options(${name} PRIVATE -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit
                         -ffunction-sections -fdata-sections)
endfunction()

# The kind-independent units (config, traj, misc, the no-heap handle stubs) as an OBJECT library.
function(flexjoint_add_firmware_common name)
  cmake_parse_arguments(FW "" "ROOT;EIGEN" "" ${ARGN})
  set(src ${FW_ROOT}/cpp/src)
  add_library(${name} OBJECT ${src}/c_api_config.cpp ${src}/c_api_traj.cpp ${src}/c_api_misc.cpp
              ${src}/c_api_handles.cpp)
  _flexjoint_firmware_flags(${name} "${FW_ROOT}" "${FW_EIGEN}")
endfunction()

function(flexjoint_add_firmware_library name)
  cmake_parse_arguments(FW "" "ROOT;EIGEN;COMMON" "KINDS" ${ARGN})
  if(NOT FW_KINDS)
    message(FATAL_ERROR "flexjoint_add_firmware_library(${name}): KINDS is empty (of ${FLEXJOINT_FIRMWARE_ALL_KINDS})")
  endif()
  foreach(kind IN LISTS FW_KINDS)
    if(NOT kind IN_LIST FLEXJOINT_FIRMWARE_ALL_KINDS)
      message(FATAL_ERROR "FLEXJOINT_FIRMWARE_KINDS: unknown kind '${kind}' (${FLEXJOINT_FIRMWARE_ALL_KINDS})")
    endif()
  endforeach()
  if(NOT FW_COMMON)
    set(FW_COMMON ${name}_common)
    flexjoint_add_firmware_common(${FW_COMMON} ROOT "${FW_ROOT}" EIGEN "${FW_EIGEN}")
  endif()
  add_library(${name} STATIC ${FW_ROOT}/cpp/src/c_api_ctrl.cpp $<TARGET_OBJECTS:${FW_COMMON}>)
  _flexjoint_firmware_flags(${name} "${FW_ROOT}" "${FW_EIGEN}")
  foreach(kind IN LISTS FLEXJOINT_FIRMWARE_ALL_KINDS)
    string(TOUPPER ${kind} up)
    if(kind IN_LIST FW_KINDS)
      target_compile_definitions(${name} PRIVATE FJ_WITH_KIND_${up}=1)
    else()
      target_compile_definitions(${name} PRIVATE FJ_WITH_KIND_${up}=0)
    endif()
  endforeach()
endfunction()
