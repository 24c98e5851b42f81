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
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  # The kernel's fixed 4-lane Highway batches need 128-bit vectors at the static target; GCC's default
  # x86-64 baseline leaves Highway only its scalar target (one lane: "Too many lanes"). x86-64-v2
  # (SSE4.2, every x86-64 CPU since 2009) gives it SSSE3. ARM's baseline has NEON already.
  add_compile_options(-march=x86-64-v2)
endif()

# Sanitizer builds (deploy/test.sh --sanitize): "address" is ASan + UBSan, plus float-to-integer
# conversions that overflow (outside GCC's "undefined" group, and the way a NaN coordinate becomes a
# wild index), where any report aborts like a memory error does; "thread" is TSan. Frame
# pointers and line tables make the reports' stacks readable. -O1 (the level the sanitizers' manuals
# suggest) instead of -O3 compiles in less than half the time (scene.cpp with GCC and ASan: 21 s
# against 51 s), which is most of what a sanitizer run costs in CI.
set(ERTVR_SANITIZE "" CACHE STRING "Sanitizers to build with: address (ASan + UBSan), thread (TSan) or empty")
set_property(CACHE ERTVR_SANITIZE PROPERTY STRINGS "" address thread)
if(ERTVR_SANITIZE STREQUAL "address")
  set(ERTVR_SANITIZER_FLAGS -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all)
elseif(ERTVR_SANITIZE STREQUAL "thread")
  set(ERTVR_SANITIZER_FLAGS -fsanitize=thread)
elseif(NOT ERTVR_SANITIZE STREQUAL "")
  message(FATAL_ERROR "ERTVR_SANITIZE is '${ERTVR_SANITIZE}'; expected address, thread or empty")
endif()
if(ERTVR_SANITIZER_FLAGS)
  add_compile_options(${ERTVR_SANITIZER_FLAGS} -O1 -fno-omit-frame-pointer -g1)
  add_link_options(${ERTVR_SANITIZER_FLAGS})
endif()

# lld links a test executable in 1.0 s where GNU ld takes 2.7 s (4.5 against 2.3 s under ASan), and a
# build links some 60 executables; CI makes three builds. GNU ld where lld is missing.
include(CheckLinkerFlag)
check_linker_flag(CXX -fuse-ld=lld ERTVR_HAVE_LLD)
if(ERTVR_HAVE_LLD)
  add_link_options(-fuse-ld=lld)
endif()

# libFuzzer harnesses (tests/fuzz, run by tests/fuzz/run.sh): every library gets libFuzzer's coverage
# instrumentation; only the harnesses link its driver. Usually combined with ERTVR_SANITIZE=address.
option(ERTVR_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)
if(ERTVR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ERTVR_FUZZ needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(cppzmq CONFIG REQUIRED)
# Image files are written through libpng and OpenEXR (common/image_file/image_file.hpp says why not
# OpenImageIO) and read back in the tests through OpenImageIO.
find_package(PNG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
# Debian 12's OpenImageIO config names OpenCV's include folder even when only the core is wanted;
# deploy/test.sh installs libopencv-core-dev so the folder exists.
find_package(OpenImageIO CONFIG REQUIRED)
# Google Highway: the ray caster's SIMD batches (one source for every x86 and ARM vector width,
# instead of intrinsics per instruction set), at the build's static target.
find_package(hwy CONFIG REQUIRED)
# HDF5 (the C library, serial): volumes stored as datasets of HDF5 files, read one hyperslab per block.
# Through pkg-config (Debian's hdf5.pc): CMake's FindHDF5 wants the C language enabled in the project.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(services)

include(CTest)
if(BUILD_TESTING)
  find_package(Catch2 REQUIRED)
  add_subdirectory(tests)
endif()
if(ERTVR_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
