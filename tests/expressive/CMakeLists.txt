# Tempo estimation on synthetic dances, the project's sample and a real capture.
odoru_gtest(tempo_test tempo_test.cc)
target_link_libraries(tempo_test PRIVATE odoru::expressive)
