cmake_minimum_required(VERSION 3.25)
project(motion-synthesis VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MOTION_FUZZ "Build only the libFuzzer targets (clang)" OFF)
option(MOTION_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

find_program(CCACHE ccache)
if(CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE})
endif()

if(MOTION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings for our own targets only (third-party headers are included as SYSTEM).
set(MOTION_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)

find_package(Threads REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PNG REQUIRED)

if(MOTION_FUZZ)
  # Fuzzing builds just the torch-free data readers with libFuzzer.
  add_subdirectory(model/data)
  add_subdirectory(tests/fuzz)
  return()
endif()

# Debian's libtorch: headers in /usr/include, the CMake config under /usr/share/cmake/Torch.
find_package(Torch REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)

enable_testing()
add_subdirectory(proto)
add_subdirectory(model)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tests)
