# The test suite: unit tests with hand-made bytes, real-file corpus tests (../shared/data, skipped
# with a message when absent), CLI tests, fuzz harnesses and benchmarks.
if(WIN32)
  # The Windows build: GoogleTest from Debian's sources (package googletest), built with MinGW.
  set(gtest_force_shared_crt ON CACHE BOOL "" FORCE)
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

# Real files that nobody on this project wrote; never copied into the repository.
set(ODORU_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of real test files (MANIFEST.tsv); tests that need it skip when it is absent")

add_library(odoru_test_support INTERFACE)
target_include_directories(odoru_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(odoru_test_support INTERFACE
  ODORU_SHARED_DATA="${ODORU_SHARED_DATA}"
  ODORU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(odoru_test_support INTERFACE GTest::gtest GTest::gtest_main)

function(odoru_gtest name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE odoru_test_support odoru::formats)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120)
endfunction()

if(ODORU_TESTS)
  add_subdirectory(formats)
  add_subdirectory(cli)
  add_subdirectory(retarget)
  add_subdirectory(expressive)
  if(NOT WIN32 AND NOT ODORU_SANITIZE)
    # three.js runs in node, a Linux program here; the Windows build writes the same VMD bytes
    # (tests/cli's drop test compares them), so the comparison is made once, in the Linux build.
    # Not in the sanitizer build: its time goes into node, and the odoru runs it makes are the
    # conversions the other tests already make there.
    add_subdirectory(integration)
  endif()
endif()
if(ODORU_FUZZ)
  add_subdirectory(fuzz)
endif()
if(ODORU_BENCH AND ODORU_TESTS)
  add_subdirectory(bench)
endif()
