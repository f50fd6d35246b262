# Against an independent MMD runtime: three.js r171 in node (tests/integration/three).
odoru_gtest(three_test three_test.cc)
target_link_libraries(three_test PRIVATE odoru::retarget nlohmann_json::nlohmann_json)
