# retarget: the canonical Skeleton and Motion, bone maps, FK/IK, key reduction (issues 3 and 5).
# The one-way dependency chain formats -> retarget -> expressive -> cli is fixed in the build.
add_library(odoru_retarget STATIC
  mmd_skeleton.cc
  mmd_eval.cc
  canonical.cc
  bone_map.cc
  bvh_source.cc
  retarget.cc
  mmd_source.cc
  bezier_fit.cc
  key_reduction.cc
  shell_error.cc
  beat_grid.cc
)
target_include_directories(odoru_retarget PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(odoru_retarget PUBLIC odoru::formats Eigen3::Eigen)
add_library(odoru::retarget ALIAS odoru_retarget)
