cmake_minimum_required(VERSION 3.22)
project(startrail VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(STARTRAIL_WERROR "Treat compiler warnings as errors" OFF)
option(STARTRAIL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(STARTRAIL_BENCH "Build the Google Benchmark programs in bench/" ON)
option(STARTRAIL_FUZZ "Build the libFuzzer targets in fuzz/ (clang++ only; ./run fuzz)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)
find_package(JPEG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CFITSIO REQUIRED IMPORTED_TARGET cfitsio)
# libdeflate: the direct PNG decoder inflates with it (image/png_direct.h), 2.5x faster than zlib.
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(GTest REQUIRED)
find_package(Ceres REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(STARTRAIL_WERROR)
  add_compile_options(-Werror)
endif()
if(STARTRAIL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  # GCC's -Wmaybe-uninitialized gives false positives under the sanitizers' instrumentation
  # (seen in Eigen's fixed-size assignments at -O1); the Release build keeps the warning.
  add_compile_options(-Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()
if(STARTRAIL_FUZZ)  # coverage for libFuzzer in every library, plus ASan + UBSan
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Where tests find the shared real frames (they skip, saying so, when it is absent).
set(STARTRAIL_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The project's shared/ folder")

enable_testing()
include(GoogleTest)
add_subdirectory(src/startrail)
if(STARTRAIL_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
add_subdirectory(tests/e2e)
if(STARTRAIL_FUZZ)
  add_subdirectory(fuzz)
endif()
