# samples: the project's own small motions, made by a generator so nothing foreign is committed.
# `cmake --build build --target samples` rewrites samples/dance.bvh, dance.vmd, natural.bvh and
# happy.bvh (the Happy filters' ground truth: parameters in make_samples.cc).
add_executable(odoru_make_samples make_samples.cc)
target_link_libraries(odoru_make_samples PRIVATE odoru::formats)
add_custom_target(samples
  COMMAND odoru_make_samples ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "Regenerating samples/dance.bvh, dance.vmd, natural.bvh and happy.bvh")
