# Dependencies of the Windows build. Debian ships the header-only ones (fmt in header-only mode,
# Eigen, nlohmann-json, CLI11, toml++, fast_float) for the host; their headers are the same for
# any target, so they are used as they are through a folder of links (adding /usr/include itself
# would mix glibc's headers into a MinGW build). ICU has no MinGW build in Debian: formats/ uses
# the Win32 API for CP932 there. GoogleTest is built from Debian's sources (package googletest).
set(ODORU_HEADERS ${CMAKE_BINARY_DIR}/debian-headers)
file(MAKE_DIRECTORY ${ODORU_HEADERS})
foreach(pair "fmt;/usr/include/fmt" "Eigen;/usr/include/eigen3/Eigen" "nlohmann;/usr/include/nlohmann"
             "CLI;/usr/include/CLI" "toml++;/usr/include/toml++" "fast_float;/usr/include/fast_float")
  list(GET pair 0 name)
  list(GET pair 1 target)
  if(NOT EXISTS ${target})
    message(FATAL_ERROR "${target} is missing: run .ci/deps (Debian packages)")
  endif()
  if(NOT EXISTS ${ODORU_HEADERS}/${name})
    file(CREATE_LINK ${target} ${ODORU_HEADERS}/${name} SYMBOLIC)
  endif()
endforeach()

add_library(odoru_header_deps INTERFACE)
target_include_directories(odoru_header_deps SYSTEM INTERFACE ${ODORU_HEADERS})
foreach(t fmt::fmt Eigen3::Eigen nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)
  string(REPLACE "::" "_" local ${t})
  add_library(${local} INTERFACE)
  target_link_libraries(${local} INTERFACE odoru_header_deps)
  add_library(${t} ALIAS ${local})
endforeach()
target_compile_definitions(fmt_fmt INTERFACE FMT_HEADER_ONLY=1)
target_compile_definitions(tomlplusplus_tomlplusplus INTERFACE TOML_HEADER_ONLY=1)
set(CLI11_INCLUDE_DIR ${ODORU_HEADERS})
set(FAST_FLOAT_INCLUDE_DIR ${ODORU_HEADERS})

# Self-contained executables: no libstdc++/libgcc/winpthread DLLs beside odoru.exe.
add_link_options(-static -static-libgcc -static-libstdc++)
# Unicode Win32 API (the W functions), no min/max macros.
add_compile_definitions(UNICODE _UNICODE NOMINMAX WIN32_LEAN_AND_MEAN _WIN32_WINNT=0x0601)
