# The executable as a user runs it (ODORU_BIN is set by odoru_gtest).
odoru_gtest(cli_test cli_test.cc)
target_link_libraries(cli_test PRIVATE nlohmann_json::nlohmann_json odoru::retarget)
target_compile_definitions(cli_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(cli_test odoru)

# The committed samples are exactly what the generator makes today.
add_test(NAME samples_are_regenerated_identically
  COMMAND ${CMAKE_COMMAND} -DGENERATOR=$<TARGET_FILE:odoru_make_samples> "-DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR}"
          -DSOURCE=${PROJECT_SOURCE_DIR}/samples -DWORK=${CMAKE_CURRENT_BINARY_DIR}/samples-check
          -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_samples.cmake)

# What a Windows user meets, on both builds (bad inputs in both languages, a kill mid-write,
# config, a batch drop) and, in the Linux build, a drop onto the Windows odoru.exe under Wine.
odoru_gtest(windows_user_test windows_user_test.cc)
target_compile_definitions(windows_user_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(windows_user_test odoru)

# Issue 16: MMD dances in, keyed like the animator's file (every VMD of ../shared/data, each
# conversion measured by odoru's player and three.js).
odoru_gtest(vmd_input_accept_test vmd_input_accept_test.cc)
target_link_libraries(vmd_input_accept_test PRIVATE odoru::retarget nlohmann_json::nlohmann_json)
target_include_directories(vmd_input_accept_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
target_compile_definitions(vmd_input_accept_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(vmd_input_accept_test odoru)

# Issue 15: the preset learned from the Bandai walk pair, given to convert, measured on the VMD
# it writes as odoru's MMD runtime plays it (default skeleton and a PMX 2.0 model).
odoru_gtest(learn_vmd_accept_test learn_vmd_accept_test.cc)
target_link_libraries(learn_vmd_accept_test PRIVATE odoru::expressive)
target_compile_definitions(learn_vmd_accept_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(learn_vmd_accept_test odoru)

# odoru preview's page in headless chromium (Debian's, WebGL through SwiftShader): the bones
# against odoru's MMD evaluator, the screenshot's pixels, no request outside the page. Linux
# only (chromium is a Linux program); one page load per case. Not in the sanitizer build (its time
# goes into chromium; the pages it loads are written by conversions other tests make there).
if(NOT WIN32 AND NOT ODORU_SANITIZE)
  find_package(ZLIB REQUIRED)
  odoru_gtest(preview_browser_test preview_browser_test.cc)
  target_link_libraries(preview_browser_test PRIVATE odoru::retarget nlohmann_json::nlohmann_json ZLIB::ZLIB)
  target_compile_definitions(preview_browser_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
  add_dependencies(preview_browser_test odoru)
endif()

# odoru preview's page as bytes, both builds: a drop's page, textures, the default skeleton's
# mesh, Debian's three.js embedded, and (Linux build) the Windows build's page under Wine.
odoru_gtest(preview_page_test preview_page_test.cc)
target_link_libraries(preview_page_test PRIVATE odoru::retarget nlohmann_json::nlohmann_json)
target_compile_definitions(preview_page_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(preview_page_test odoru)

# Issue 12: the song's acceptance, on converted files played back (Perfume A, samples/natural.bvh
# with a drum track made by the test).
odoru_gtest(song_accept_test song_accept_test.cc)
target_link_libraries(song_accept_test PRIVATE odoru_cli)

# Issue 14: --threads 1, 2 and 3 write the same bytes (a capture and an MMD dance, styled).
odoru_gtest(threads_test threads_test.cc)
target_compile_definitions(threads_test PRIVATE ODORU_BIN="$<TARGET_FILE:odoru>")
add_dependencies(threads_test odoru)
