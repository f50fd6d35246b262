# Tempo estimation on synthetic dances, the project's sample and a real capture.
odoru_gtest(tempo_test tempo_test.cc)
target_link_libraries(tempo_test PRIVATE odoru::expressive)
# Knee filter and feet on hand-made legs, the real Perfume take and the synthetic ground truth.
odoru_gtest(knee_feet_test knee_feet_test.cc)
target_link_libraries(knee_feet_test PRIVATE odoru::expressive)
# Weight Effort, segments, timing filters A/B and DTW: hand-made rotations, synthetic dances, Perfume.
odoru_gtest(timing_test timing_test.cc)
target_link_libraries(timing_test PRIVATE odoru::expressive)
# Issue 4's acceptance list, point by point: Perfume, walk.vmd and the synthetic ground truth.
odoru_gtest(style_accept_test style_accept_test.cc)
target_link_libraries(style_accept_test PRIVATE odoru::expressive)
# learn: a preset from the ground truth's Natural/Happy pair (samples/natural.bvh, happy.bvh).
odoru_gtest(learn_test learn_test.cc)
target_link_libraries(learn_test PRIVATE odoru::expressive)
# Issue 15: learn on takes of different lengths (synthetic, stretched, Bandai Namco), presets on
# other dances, averaging; the posture filters; SHA-256 for the provenance.
odoru_gtest(learn_data_test learn_data_test.cc)
target_link_libraries(learn_data_test PRIVATE odoru::expressive)
odoru_gtest(posture_test posture_test.cc)
target_link_libraries(posture_test PRIVATE odoru::expressive)
odoru_gtest(sha256_test sha256_test.cc)
target_link_libraries(sha256_test PRIVATE odoru::expressive)

# Issue 12, the song: synthetic click/drum songs (steady, tempo change, swing, verse/chorus) read
# through libsndfile (WAV; a click song in FLAC, Ogg Vorbis/Opus and MP3 too: both builds must
# read all but MP3); beats, tempo, alignment of a synthetic dance, bar cuts, --strength auto.
odoru_gtest(song_test song_test.cc)
target_link_libraries(song_test PRIVATE odoru::expressive)
