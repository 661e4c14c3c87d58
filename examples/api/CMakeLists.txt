# An outside project using the installed demcal engine:
#   cmake -S examples/api -B build-api -DCMAKE_PREFIX_PATH=<install prefix> && cmake --build build-api
cmake_minimum_required(VERSION 3.25)
project(demcal_api_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(demcal REQUIRED)
add_executable(drop_on_plate main.cpp)
target_link_libraries(drop_on_plate PRIVATE demcal::engine)
