# Consumer that builds flexjoint as part of its own tree (FetchContent from a
# local checkout; point FLEXJOINT_SOURCE_DIR at it, or replace SOURCE_DIR by
# GIT_REPOSITORY/GIT_TAG). add_subdirectory(${FLEXJOINT_SOURCE_DIR} flexjoint)
# works the same way. The in-tree targets carry the package's names.
cmake_minimum_required(VERSION 3.18)
project(flexjoint_consumer_subdirectory LANGUAGES C CXX)
set(FLEXJOINT_SOURCE_DIR "${CMAKE_CURRENT_LIST_DIR}/../../.." CACHE PATH "flexjoint checkout")
include(FetchContent)
FetchContent_Declare(flexjoint SOURCE_DIR ${FLEXJOINT_SOURCE_DIR})
FetchContent_MakeAvailable(flexjoint)
add_executable(consumer_c ../consumer.c)
target_link_libraries(consumer_c PRIVATE flexjoint::flexjoint m)
add_executable(consumer_cpp ../consumer.cpp)
target_link_libraries(consumer_cpp PRIVATE flexjoint::core)
