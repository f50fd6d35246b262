cmake_minimum_required(VERSION 3.25)
project(odoru VERSION 0.1.0 LANGUAGES CXX)

# Layout fixed by the design card: formats -> retarget -> expressive -> cli; tests and samples
# sit beside them. Every dependency is a Debian package; nothing is downloaded at build time.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ODORU_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ODORU_FUZZ "Build the libFuzzer harnesses (needs clang)" OFF)
option(ODORU_TESTS "Build the test suite" ON)
option(ODORU_BENCH "Build the Google Benchmark programs" ON)

if(ODORU_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ODORU_FUZZ)
  # Every object gets coverage instrumentation; only the harnesses link the fuzzer's main().
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
endif()

if(WIN32)
  # The Windows build (MinGW-w64 from Debian, .ci/mingw-w64.cmake): header-only dependencies,
  # the Win32 API instead of ICU, GoogleTest from Debian's sources.
  include(.ci/windows-deps.cmake)
else()
  find_package(ICU REQUIRED COMPONENTS uc)
  find_package(fmt REQUIRED)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(CLI11 QUIET)
  find_package(tomlplusplus REQUIRED)
  find_path(FAST_FLOAT_INCLUDE_DIR fast_float/fast_float.h REQUIRED)
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
endif()

add_subdirectory(formats)
add_subdirectory(retarget)
add_subdirectory(expressive)
add_subdirectory(cli)
add_subdirectory(samples)

if(ODORU_TESTS OR ODORU_FUZZ)
  enable_testing()
  add_subdirectory(tests)
endif()
