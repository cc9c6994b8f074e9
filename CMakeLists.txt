cmake_minimum_required(VERSION 3.18)
project(flexjoint VERSION 0.1.0 LANGUAGES C CXX)

# Standalone build: the library, tests, example and (optionally) benchmarks.
# Under scikit-build-core (pip install .) only the shared library is built and
# installed inside the Python package.
if(DEFINED SKBUILD)
  set(_fj_default_extras OFF)
else()
  set(_fj_default_extras ON)
endif()
option(FLEXJOINT_BUILD_TESTS "Build the GoogleTest suite and the C example" ${_fj_default_extras})
option(FLEXJOINT_BUILD_BENCH "Build the Google Benchmark programs" OFF)
option(FLEXJOINT_WERROR "Treat warnings as errors" OFF)
set(FLEXJOINT_SANITIZE "" CACHE STRING "Sanitizers for tests and library, e.g. address,undefined")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(FLEXJOINT_SANITIZE)
  add_compile_options(-fsanitize=${FLEXJOINT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${FLEXJOINT_SANITIZE})
endif()

# ---- the header library ----------------------------------------------------
add_library(flexjoint_core INTERFACE)
add_library(flexjoint::core ALIAS flexjoint_core)
target_include_directories(flexjoint_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(flexjoint_core INTERFACE cxx_std_17)
target_link_libraries(flexjoint_core INTERFACE Eigen3::Eigen)

add_library(flexjoint_warnings INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(flexjoint_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion
    -Wformat=2 -Wimplicit-fallthrough)
  if(FLEXJOINT_WERROR)
    target_compile_options(flexjoint_warnings INTERFACE -Werror)
  endif()
endif()

# ---- the C API shared library ---------------------------------------------
add_library(flexjoint SHARED cpp/src/c_api.cpp)
add_library(flexjoint::c ALIAS flexjoint)
target_link_libraries(flexjoint PRIVATE flexjoint_core flexjoint_warnings)
target_include_directories(flexjoint PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_compile_definitions(flexjoint PRIVATE FLEXJOINT_BUILDING_LIBRARY EIGEN_NO_DEBUG)
set_target_properties(flexjoint PROPERTIES
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION 1)

if(DEFINED SKBUILD)
  # Inside the wheel: flexjoint/libflexjoint.so next to the Python modules.
  set_target_properties(flexjoint PROPERTIES VERSION "" SOVERSION "")
  install(TARGETS flexjoint LIBRARY DESTINATION flexjoint RUNTIME DESTINATION flexjoint)
else()
  include(GNUInstallDirs)
  install(TARGETS flexjoint LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY cpp/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endif()

# ---- tests, example, benchmarks -------------------------------------------
if(FLEXJOINT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp/tests)
  add_subdirectory(examples/c)
  add_subdirectory(firmware/cortex-m)  # host build of the Cortex-M firmware loop (issue 8)
  add_subdirectory(examples/rt)  # Linux real-time loop (issue 8)
endif()
if(FLEXJOINT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
