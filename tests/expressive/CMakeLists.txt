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
# Issue 12, the song: synthetic click/drum songs (steady, tempo change, swing, verse/chorus) read
# through libsndfile; beats, tempo, alignment of a synthetic dance, bar cuts, --strength auto.
odoru_gtest(song_test song_test.cc)
target_link_libraries(song_test PRIVATE odoru::expressive)
