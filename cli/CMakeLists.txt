add_executable(odoru main.cc)
target_link_libraries(odoru PRIVATE odoru::formats)
