# A program that uses an installed pchekov (docs/install.md):
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=<prefix>
#   cmake --build build-example && build-example/pchekov_example
cmake_minimum_required(VERSION 3.16)
project(pchekov_example LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(pchekov 0.1 REQUIRED)

add_executable(pchekov_example main.cc)
target_link_libraries(pchekov_example PRIVATE pchekov::pchekov)
