# expressive: Weight Effort, segments, timing and knee filters, presets, tempo (issue 4).
# Works on retarget's canonical Motion + Skeleton; depends on retarget only.
add_library(odoru_expressive STATIC
  tempo.cc
)
target_include_directories(odoru_expressive PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(odoru_expressive PUBLIC odoru::retarget)
add_library(odoru::expressive ALIAS odoru_expressive)
