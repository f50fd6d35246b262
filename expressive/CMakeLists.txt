# expressive: Weight Effort, segments, timing and knee filters, presets (issue 4).
# Interface target until its sources land; depends on retarget only.
add_library(odoru_expressive INTERFACE)
target_link_libraries(odoru_expressive INTERFACE odoru::retarget)
add_library(odoru::expressive ALIAS odoru_expressive)
