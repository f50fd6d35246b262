# libFuzzer harnesses, one per reader (clang only: configure with -DODORU_FUZZ=ON and
# CMAKE_CXX_COMPILER=clang++). tests/fuzz/run seeds each with the real files and runs it.
foreach(reader vmd pmx pmd bvh)
  add_executable(fuzz_${reader} fuzz_${reader}.cc)
  target_link_libraries(fuzz_${reader} PRIVATE odoru::formats)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
endforeach()

# The whole pipeline (issue 11): BVH bytes through convert (style none and happy, beat keys).
add_executable(fuzz_convert fuzz_convert.cc)
target_link_libraries(fuzz_convert PRIVATE odoru_cli)
target_include_directories(fuzz_convert PRIVATE ${PROJECT_SOURCE_DIR})
target_link_options(fuzz_convert PRIVATE -fsanitize=fuzzer)
