# A tiny external runner built against the *installed* fieldsense core:
#   cmake -S examples/minimal_runner -B build-example -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.25)
project(minimal_runner LANGUAGES CXX)
find_package(fieldsense 0.1 CONFIG REQUIRED)
add_executable(minimal_runner main.cpp)
target_link_libraries(minimal_runner PRIVATE fieldsense::core)
