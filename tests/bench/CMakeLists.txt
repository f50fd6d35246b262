# Google Benchmark programs (not tests: they report figures, they do not pass or fail).
find_package(benchmark REQUIRED)
add_executable(odoru_bench formats_bench.cc)
target_link_libraries(odoru_bench PRIVATE odoru::formats benchmark::benchmark)
target_compile_definitions(odoru_bench PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")

add_executable(odoru_retarget_bench retarget_bench.cc)
target_link_libraries(odoru_retarget_bench PRIVATE odoru::retarget benchmark::benchmark)
target_compile_definitions(odoru_retarget_bench PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")

add_executable(odoru_reduction_bench reduction_bench.cc)
target_link_libraries(odoru_reduction_bench PRIVATE odoru::expressive odoru::retarget benchmark::benchmark)
target_compile_definitions(odoru_reduction_bench PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")

# The whole expressive filter (apply_style "happy") on perfume_A_test.bvh at 30 fps (issue 4).
add_executable(odoru_style_bench style_bench.cc)
target_link_libraries(odoru_style_bench PRIVATE odoru::expressive odoru::retarget benchmark::benchmark)
target_compile_definitions(odoru_style_bench PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")

# What key reduction can reach (tolerance sweep, the no-accumulation bound): figures for issue 5.
add_executable(odoru_reduction_limits reduction_limits.cc)
target_link_libraries(odoru_reduction_limits PRIVATE odoru::expressive odoru::retarget)
target_compile_definitions(odoru_reduction_limits PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")

# The long inputs of the whole-process benchmarks (issue 14), made from the shared files.
add_executable(odoru_make_long_inputs make_long_inputs.cc)
target_link_libraries(odoru_make_long_inputs PRIVATE odoru::formats)
target_compile_definitions(odoru_make_long_inputs PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")

# Each stage of the Perfume x1 conversion timed alone: read, tempo, style, retarget, reduce,
# write (issue 14).
add_executable(odoru_stages_bench stages_bench.cc)
target_link_libraries(odoru_stages_bench PRIVATE odoru::expressive odoru::retarget benchmark::benchmark)
target_compile_definitions(odoru_stages_bench PRIVATE ODORU_SHARED_DATA="${ODORU_SHARED_DATA}")
