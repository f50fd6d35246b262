# expressive: Weight Effort, segments, timing and knee filters, presets, tempo (issue 4).
# Works on retarget's canonical Motion + Skeleton; depends on retarget only.
add_library(odoru_expressive STATIC
  tempo.cc
  weight_effort.cc
  segments.cc
  time_warp.cc
  dtw.cc
  knee_filter.cc
  ground.cc
  style.cc
  learn.cc
  posture.cc
  sha256.cc
  song_beats.cc
  ${CMAKE_CURRENT_BINARY_DIR}/generated/expressive/builtin_styles.h
)
file(GLOB ODORU_STYLE_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/styles/*.json)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/expressive/builtin_styles.h
  COMMAND ${CMAKE_COMMAND} -DSTYLES=${CMAKE_CURRENT_SOURCE_DIR}/styles
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/expressive/builtin_styles.h
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_styles.cmake
  DEPENDS ${ODORU_STYLE_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_styles.cmake
  COMMENT "Embedding the style presets")
target_include_directories(odoru_expressive PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(odoru_expressive PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(odoru_expressive PUBLIC odoru::retarget PRIVATE nlohmann_json::nlohmann_json)
add_library(odoru::expressive ALIAS odoru_expressive)
# The fuzzing build (.ci/test: one clang build for the sanitized tests and the harnesses) gives
# every object libFuzzer's coverage hooks, but no harness reaches learning (fuzz_convert stops at
# convert), and in DTW's inner loop the hooks cost more than ASan itself: without them here the
# sanitized suite's learn tests run 3-4x faster (Learn.SeveralPairsCarryTheirProvenance 70 -> 18 s)
# and the whole sanitized suite 430 -> 303 s on the 2-core machine. ASan and UBSan stay on.
if(ODORU_FUZZ)
  set_source_files_properties(dtw.cc learn.cc PROPERTIES COMPILE_OPTIONS "-fno-sanitize=fuzzer-no-link")
endif()
