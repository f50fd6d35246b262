# retarget: the canonical Skeleton and Motion, bone maps, FK/IK, key reduction (issues 3 and 5).
# Until its sources land it is an interface target, so the one-way dependency chain
# formats -> retarget -> expressive -> cli is already fixed in the build.
add_library(odoru_retarget INTERFACE)
target_link_libraries(odoru_retarget INTERFACE odoru::formats Eigen3::Eigen)
add_library(odoru::retarget ALIAS odoru_retarget)
