# Install rules of the standalone build: the library with its SONAME links, the
# headers, a CMake package (find_package(flexjoint CONFIG): flexjoint::core,
# flexjoint::flexjoint) and pkg-config files (flexjoint.pc: the C library;
# flexjoint-core.pc: the header-only C++ core, requires eigen3).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(FLEXJOINT_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/flexjoint" CACHE STRING
    "Where flexjointConfig.cmake is installed (relative to the prefix)")

install(TARGETS flexjoint flexjoint_core EXPORT flexjointTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY cpp/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT flexjointTargets NAMESPACE flexjoint:: DESTINATION ${FLEXJOINT_INSTALL_CMAKEDIR})

configure_package_config_file(cmake/flexjointConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/flexjointConfig.cmake
  INSTALL_DESTINATION ${FLEXJOINT_INSTALL_CMAKEDIR})
# 0.x: a minor release may break the API, so only the same major.minor is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/flexjointConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flexjointConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/flexjointConfigVersion.cmake
        DESTINATION ${FLEXJOINT_INSTALL_CMAKEDIR})

# pkg-config: prefix is found from the .pc file's own place (${pcfiledir}, pkg-config and pkgconf both
# define it), and the paths are relative to ${prefix} when they are relative: an install with
# `cmake --install B --prefix P` (another prefix than the configured one) or a moved prefix keeps working.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(FLEXJOINT_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH _flexjoint_pc_up "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
  string(REGEX REPLACE "/$" "" _flexjoint_pc_up "${_flexjoint_pc_up}")
  set(FLEXJOINT_PC_PREFIX "\${pcfiledir}/${_flexjoint_pc_up}")
endif()
foreach(_dir LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_${_dir}}")
    set(FLEXJOINT_PC_${_dir} "${CMAKE_INSTALL_${_dir}}")
  else()
    set(FLEXJOINT_PC_${_dir} "\${prefix}/${CMAKE_INSTALL_${_dir}}")
  endif()
endforeach()
configure_file(cmake/flexjoint.pc.in ${CMAKE_CURRENT_BINARY_DIR}/flexjoint.pc @ONLY)
configure_file(cmake/flexjoint-core.pc.in ${CMAKE_CURRENT_BINARY_DIR}/flexjoint-core.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flexjoint.pc ${CMAKE_CURRENT_BINARY_DIR}/flexjoint-core.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
