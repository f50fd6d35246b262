odoru_gtest(formats_test
  text_test.cc
  cp932_backends_test.cc
  vmd_test.cc
  pmx_test.cc
  pmd_test.cc
  bvh_test.cc
)
