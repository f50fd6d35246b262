# cli: the odoru executable. Thin: argument parsing and reports; the work is in the libraries.
add_library(odoru_cli STATIC analyze.cc beats.cc common.cc console.cc convert.cc drop.cc inspect.cc learn.cc messages.cc preview.cc rewrite.cc settings.cc)
target_include_directories(odoru_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(odoru_cli SYSTEM PUBLIC ${CLI11_INCLUDE_DIR})
target_link_libraries(odoru_cli PUBLIC odoru::expressive odoru::retarget odoru::formats nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus)

add_executable(odoru main.cc)
target_link_libraries(odoru PRIVATE odoru_cli)
if(WIN32)
  # wmain: the command line as UTF-16, so any Japanese path arrives intact.
  target_link_options(odoru PRIVATE -municode)
  set_target_properties(odoru PROPERTIES OUTPUT_NAME odoru)
endif()
