# Writes OUT: a header holding every preset in expressive/styles/ as a raw string, so the
# built-in styles are the same files the README points users to.
file(GLOB files "${STYLES}/*.json")
list(SORT files)
set(body "")
foreach(f IN LISTS files)
  get_filename_component(name "${f}" NAME_WE)
  file(READ "${f}" text)
  string(APPEND body "    {\"${name}\", R\"odoru_json(${text})odoru_json\"},\n")
endforeach()
file(WRITE "${OUT}.tmp" "// Generated from expressive/styles/*.json by expressive/embed_styles.cmake; do not edit.
#pragma once
#include <array>
#include <string_view>
namespace odoru::expressive {
struct BuiltinStyle { std::string_view name, json; };
inline constexpr BuiltinStyle kBuiltinStyles[] = {
${body}};
}  // namespace odoru::expressive
")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different "${OUT}.tmp" "${OUT}")
