# libFuzzer harnesses, one per reader (clang only: configure with -DODORU_FUZZ=ON and
# CMAKE_CXX_COMPILER=clang++). tests/fuzz/run seeds each with the real files and runs it.
foreach(reader vmd pmx pmd bvh)
  add_executable(fuzz_${reader} fuzz_${reader}.cc)
  target_link_libraries(fuzz_${reader} PRIVATE odoru::formats)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
endforeach()
