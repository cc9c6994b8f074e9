# Consumer of an installed flexjoint through its CMake package:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.18)
project(flexjoint_consumer_find_package LANGUAGES C CXX)
find_package(flexjoint 0.1 CONFIG REQUIRED)
add_executable(consumer_c ../consumer.c)
target_link_libraries(consumer_c PRIVATE flexjoint::flexjoint m)
add_executable(consumer_cpp ../consumer.cpp)
target_link_libraries(consumer_cpp PRIVATE flexjoint::core)
