# Against an independent MMD runtime: three.js r171 in node (tests/integration/three).
odoru_gtest(three_test three_test.cc)
target_link_libraries(three_test PRIVATE odoru::retarget nlohmann_json::nlohmann_json)

# Issue 15: the preset learned from the Bandai walk pair, the VMDs convert writes with and without
# it played by three.js on a PMX 2.0 model (learn_walk.h's features, beside odoru's runtime's).
odoru_gtest(learn_three_test learn_three_test.cc)
target_link_libraries(learn_three_test PRIVATE odoru::expressive nlohmann_json::nlohmann_json)
target_include_directories(learn_three_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/cli)
target_compile_definitions(learn_three_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(learn_three_test odoru)
