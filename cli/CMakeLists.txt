# cli: the odoru executable. Thin: argument parsing and reports; the work is in the libraries.

# Debian's three.js (libjs-three) for `odoru preview`, embedded as string data. The cross build
# (Windows) takes the same files from the Linux build host.
set(ODORU_THREE_DIR /usr/share/javascript/three CACHE PATH "Debian libjs-three's folder (three.js r111)")
if(NOT EXISTS ${ODORU_THREE_DIR}/three.min.js)
  message(FATAL_ERROR "${ODORU_THREE_DIR}/three.min.js is missing: install Debian's libjs-three (.ci/deps)")
endif()
set(ODORU_THREE_FILES three.min.js examples/js/libs/mmdparser.module.js examples/js/loaders/TGALoader.js
    examples/js/loaders/MMDLoader.js examples/js/animation/CCDIKSolver.js examples/js/animation/MMDAnimationHelper.js
    examples/js/controls/OrbitControls.js)
list(TRANSFORM ODORU_THREE_FILES PREPEND ${ODORU_THREE_DIR}/)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/three_js.cc
  COMMAND ${CMAKE_COMMAND} -DTHREE_DIR=${ODORU_THREE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/three_js.cc
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_three.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embed_three.cmake ${ODORU_THREE_FILES}
  COMMENT "Embedding Debian's three.js for odoru preview")

add_library(odoru_cli STATIC analyze.cc beats.cc common.cc console.cc convert.cc drop.cc inspect.cc learn.cc messages.cc preview.cc
  preview_model.cc rewrite.cc settings.cc ${CMAKE_CURRENT_BINARY_DIR}/three_js.cc)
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
