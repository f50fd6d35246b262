odoru_gtest(retarget_test mmd_eval_test.cc planting_test.cc)
target_link_libraries(retarget_test PRIVATE odoru::retarget)

# Retargeting acceptance on the real files (direction fidelity, feet, scale).
odoru_gtest(retarget_accept_test retarget_test.cc)
target_link_libraries(retarget_accept_test PRIVATE odoru::retarget)

# Key reduction on the beat grid: Bézier fitting, the shell error, acceptance on real files.
odoru_gtest(key_reduction_test key_reduction_test.cc)
target_link_libraries(key_reduction_test PRIVATE odoru::retarget odoru::expressive)
# The reduced keys re-measured by three.js (tests/integration/three_play.h).
target_include_directories(key_reduction_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
target_link_libraries(key_reduction_test PRIVATE nlohmann_json::nlohmann_json)
