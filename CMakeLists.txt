# stacom.cpp — object-guided human–human co-manipulation motion generation, a native CPU engine.
cmake_minimum_required(VERSION 3.20)
project(stacom VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(STACOM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(STACOM_BUILD_TESTS "Build the doctest suite" ON)
option(STACOM_BUILD_BENCHMARKS "Build stacom-bench" ON)
option(STACOM_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(STACOM_WERROR "Treat warnings as errors" OFF)

# No -ffast-math anywhere: parity with PyTorch depends on IEEE semantics. The optimised
# kernels select their instruction set at run time (per-function target attributes), so the
# binary itself targets baseline x86-64 and runs on any x86-64 CPU.
add_compile_options(-Wall -Wextra)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(StacomIsa)  # stacom_isa_sources(): the flags of the *_avx512.cpp / *_avx2.cpp files
if(STACOM_WERROR)
  add_compile_options(-Werror)
endif()
if(STACOM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(ZLIB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
if(STACOM_BUILD_TESTS)
  find_package(doctest REQUIRED)
endif()

# Shared data beside the checkout (../shared/data); tests skip with a message when it is absent.
set(STACOM_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real test data folder")

add_subdirectory(kernels)
add_subdirectory(weights_format)
add_subdirectory(physics)
add_subdirectory(engine)
add_subdirectory(tools)
if(STACOM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STACOM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
