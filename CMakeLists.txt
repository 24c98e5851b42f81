cmake_minimum_required(VERSION 3.25)
project(ertvr VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)
# The per-sample loop benefits from the host's vector units; container images turn this off.
option(ERTVR_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
if(ERTVR_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(cppzmq CONFIG REQUIRED)
# Debian 12's OpenImageIO config names OpenCV's include folder even when only the core is wanted;
# deploy/test.sh installs libopencv-core-dev so the folder exists.
find_package(OpenImageIO CONFIG REQUIRED)

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(services)

include(CTest)
if(BUILD_TESTING)
  find_package(Catch2 REQUIRED)
  add_subdirectory(tests)
endif()
