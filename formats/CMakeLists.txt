# formats: byte-exact readers and writers (VMD, PMX, PMD, BVH) and MMD text encodings.
# Structs mirror the files; no animation maths here.
add_library(odoru_formats
  diagnostics.cc
  file_io.cc
  text.cc
  $<IF:$<BOOL:${WIN32}>,cp932_win32.cc,cp932_icu.cc>
  vmd.cc
  pmx.cc
  pmd.cc
  bvh.cc
  song.cc
)
target_include_directories(odoru_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(odoru_formats PRIVATE ${FAST_FLOAT_INCLUDE_DIR})
target_link_libraries(odoru_formats PUBLIC fmt::fmt)
# The song (issue 12): libsndfile, Debian's libsndfile1-dev on Linux; on Windows the static
# MinGW build .ci/windows-audio makes from Debian's source packages, whose codec libraries
# (FLAC, Vorbis, Opus, Ogg) a static libsndfile needs after it on the link line:
# SNDFILE_EXTRA_LIBS, which .ci/windows sets (empty for the shared libsndfile of Linux).
find_path(SNDFILE_INCLUDE_DIR sndfile.h REQUIRED)
find_library(SNDFILE_LIBRARY NAMES sndfile libsndfile REQUIRED)
set(SNDFILE_EXTRA_LIBS "" CACHE STRING "Libraries a static libsndfile needs after it (the Windows build's codecs)")
target_include_directories(odoru_formats SYSTEM PRIVATE ${SNDFILE_INCLUDE_DIR})
target_link_libraries(odoru_formats PRIVATE ${SNDFILE_LIBRARY} ${SNDFILE_EXTRA_LIBS})
if(NOT WIN32)
  target_link_libraries(odoru_formats PRIVATE ICU::uc)
endif()
add_library(odoru::formats ALIAS odoru_formats)
