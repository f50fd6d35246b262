// BVH texts written out by hand with the joints, channels, offsets and values they must give,
// the error cases with the line they must name, hostile inputs, and the real files of
// ../shared/data/bvh with the facts listed in MANIFEST.tsv.
#include "formats/bvh.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "test_data.h"

namespace odoru::formats {
namespace {

using C = BvhChannel;

Bytes bytes(std::string_view s) {
  return Bytes(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
}

// Lines joined with LF (each line ends with one), so a test can name line numbers.
std::string lines(std::initializer_list<std::string_view> ls) {
  std::string out;
  for (std::string_view l : ls) {
    out += l;
    out += '\n';
  }
  return out;
}

Result<BvhMotion> read(std::string_view text, Warnings& warnings) {
  return read_bvh(bytes(text), warnings);
}

// Bit-for-bit comparison of two motions (== on doubles would call -0 and 0 equal).
bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
void expect_identical(const BvhMotion& a, const BvhMotion& b) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    const BvhJoint& x = a.joints[i];
    const BvhJoint& y = b.joints[i];
    EXPECT_EQ(x.name, y.name) << i;
    EXPECT_EQ(x.parent, y.parent) << x.name;
    EXPECT_EQ(x.channels, y.channels) << x.name;
    EXPECT_EQ(x.first_channel, y.first_channel) << x.name;
    EXPECT_EQ(x.has_end_site, y.has_end_site) << x.name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_TRUE(same_bits(x.offset[k], y.offset[k])) << x.name;
      EXPECT_TRUE(same_bits(x.end_site[k], y.end_site[k])) << x.name;
    }
  }
  EXPECT_EQ(a.frame_count, b.frame_count);
  EXPECT_TRUE(same_bits(a.frame_time, b.frame_time));
  ASSERT_EQ(a.values.size(), b.values.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.values.size(); ++i)
    if (!same_bits(a.values[i], b.values[i]) && differing++ < 5)
      ADD_FAILURE() << "value " << i << ": " << a.values[i] << " vs " << b.values[i];
  EXPECT_EQ(differing, 0u);
}

// Reads, writes, reads again: the second read must equal the first bit for bit, with no warnings.
void expect_round_trip(const BvhMotion& m) {
  const std::string text = write_bvh(m);
  Warnings warnings;
  auto again = read(text, warnings);
  ASSERT_TRUE(again.ok()) << describe(again.error()) << "\n" << text.substr(0, 2000);
  EXPECT_TRUE(warnings.empty());
  expect_identical(m, again.value());
}

// Expects an error at 1-based `line` in `section` whose text contains `needle`.
void expect_error(std::string_view text, std::uint64_t line, std::string_view section,
                  std::string_view needle) {
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_FALSE(r.ok()) << "expected an error containing \"" << needle << "\"";
  const Diagnostic& d = r.error();
  EXPECT_EQ(d.line, line) << describe(d);
  EXPECT_EQ(d.section, section) << describe(d);
  EXPECT_NE(d.what.find(needle), std::string::npos) << describe(d);
  // The offset is where the named line starts or inside it.
  std::uint64_t l = 1;
  for (std::size_t i = 0; i < d.offset && i < text.size(); ++i) l += text[i] == '\n';
  EXPECT_EQ(l, d.line) << "offset " << d.offset << " is not on line " << d.line;
}

// A small valid file used by the error tests, which change one line of it.
const std::initializer_list<std::string_view> kSmall = {
    "HIERARCHY",                                                                 // 1
    "ROOT Hips",                                                                 // 2
    "{",                                                                         // 3
    "\tOFFSET 0 0 0",                                                            // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",  // 5
    "\tJOINT Chest",                                                             // 6
    "\t{",                                                                       // 7
    "\t\tOFFSET 0 10 0",                                                         // 8
    "\t\tCHANNELS 3 Zrotation Yrotation Xrotation",                              // 9
    "\t\tEnd Site",                                                              // 10
    "\t\t{",                                                                     // 11
    "\t\t\tOFFSET 0 5 0",                                                        // 12
    "\t\t}",                                                                     // 13
    "\t}",                                                                       // 14
    "}",                                                                         // 15
    "MOTION",                                                                    // 16
    "Frames: 2",                                                                 // 17
    "Frame Time: 0.0333333",                                                     // 18
    "1 2 3 4 5 6 7 8 9",                                                         // 19
    "10 11 12 13 14 15 16 17 18",                                                // 20
};

// kSmall with some lines (1-based) replaced; an empty replacement leaves the line empty.
std::string small_with(std::initializer_list<std::pair<std::size_t, std::string_view>> edits) {
  std::string out;
  std::size_t i = 1;
  for (std::string_view l : kSmall) {
    for (const auto& [n, replacement] : edits)
      if (n == i) l = replacement;
    out += l;
    out += '\n';
    ++i;
  }
  return out;
}
std::string small_with(std::size_t n, std::string_view replacement) {
  return small_with({{n, replacement}});
}
std::string small() { return small_with({}); }

TEST(BvhReader, SmallFileGivesTheWrittenOutJointsAndValues) {
  Warnings warnings;
  auto r = read(small(), warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty());
  const BvhMotion& m = r.value();
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[0].name, "Hips");
  EXPECT_EQ(m.joints[0].parent, -1);
  EXPECT_EQ(m.joints[0].channels, (std::vector<C>{C::kXposition, C::kYposition, C::kZposition,
                                                  C::kZrotation, C::kXrotation, C::kYrotation}));
  EXPECT_EQ(m.joints[0].first_channel, 0u);
  EXPECT_FALSE(m.joints[0].has_end_site);
  EXPECT_EQ(m.joints[1].name, "Chest");
  EXPECT_EQ(m.joints[1].parent, 0);
  EXPECT_EQ(m.joints[1].offset, (Vec3d{0, 10, 0}));
  EXPECT_EQ(m.joints[1].channels, (std::vector<C>{C::kZrotation, C::kYrotation, C::kXrotation}));
  EXPECT_EQ(m.joints[1].first_channel, 6u);
  EXPECT_TRUE(m.joints[1].has_end_site);
  EXPECT_EQ(m.joints[1].end_site, (Vec3d{0, 5, 0}));
  EXPECT_EQ(m.channel_count(), 9u);
  EXPECT_EQ(m.end_site_count(), 1u);
  EXPECT_EQ(m.frame_count, 2u);
  EXPECT_EQ(m.frame_time, 0.0333333);
  EXPECT_EQ(m.values, (std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9,  //
                                           10, 11, 12, 13, 14, 15, 16, 17, 18}));
  ASSERT_EQ(m.frame(1).size(), 9u);
  EXPECT_EQ(m.frame(1)[0], 10);
  EXPECT_TRUE(m.frame(2).empty());
}

TEST(BvhReader, MixedOrdersSixChannelJointsAndStackedDummyRoots) {
  // daito -> Solving -> Hips as in vicon_6ch_all_joints.bvh; 6-channel non-root joints as in the
  // Vicon and Bandai Namco files; ZYX legs and ZXY arms in one file as in CMU 94_01.
  const std::string text = lines({
      "HIERARCHY",
      "ROOT daito",
      "{",
      "  OFFSET 0 0 0",
      "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
      "  JOINT Solving",
      "  {",
      "    OFFSET 0 0 0",
      "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
      "    JOINT Hips",
      "    {",
      "      OFFSET 9.05285 -0.517049 87.4093",
      "      CHANNELS 6 Yposition Xposition Zposition Yrotation Xrotation Zrotation",
      "      JOINT LeftUpLeg",
      "      {",
      "        OFFSET 1.5 -2 0.25",
      "        CHANNELS 3 Zrotation Yrotation Xrotation",
      "        End Site",
      "        {",
      "          OFFSET 0 -7 0",
      "        }",
      "      }",
      "      JOINT LeftArm",
      "      {",
      "        OFFSET -3 4 0",
      "        CHANNELS 3 Zrotation Xrotation Yrotation",
      "        JOINT LeftHand",
      "        {",
      "          OFFSET 0 -5 0",
      "          CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
      "          End Site",
      "          {",
      "            OFFSET 0 -1.5 0",
      "          }",
      "        }",
      "      }",
      "    }",
      "  }",
      "}",
      "MOTION",
      "Frames: 1",
      "Frame Time: 0.0166667",
      "0 0 0 90 -3.50835e-15 90 0 0 0 -0 -1.31542e-47 -0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 "
      "16 17 18",
  });
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty());
  const BvhMotion& m = r.value();
  struct Expected {
    const char* name;
    int parent;
    Vec3d offset;
    std::vector<C> channels;
    std::size_t first;
    bool end;
    Vec3d end_site;
  };
  const std::vector<Expected> expected = {
      {"daito",
       -1,
       {0, 0, 0},
       {C::kXposition, C::kYposition, C::kZposition, C::kZrotation, C::kXrotation, C::kYrotation},
       0,
       false,
       {0, 0, 0}},
      {"Solving",
       0,
       {0, 0, 0},
       {C::kXposition, C::kYposition, C::kZposition, C::kZrotation, C::kXrotation, C::kYrotation},
       6,
       false,
       {0, 0, 0}},
      {"Hips",
       1,
       {9.05285, -0.517049, 87.4093},
       {C::kYposition, C::kXposition, C::kZposition, C::kYrotation, C::kXrotation, C::kZrotation},
       12,
       false,
       {0, 0, 0}},
      {"LeftUpLeg",
       2,
       {1.5, -2, 0.25},
       {C::kZrotation, C::kYrotation, C::kXrotation},
       18,
       true,
       {0, -7, 0}},
      {"LeftArm",
       2,
       {-3, 4, 0},
       {C::kZrotation, C::kXrotation, C::kYrotation},
       21,
       false,
       {0, 0, 0}},
      {"LeftHand",
       4,
       {0, -5, 0},
       {C::kXposition, C::kYposition, C::kZposition, C::kXrotation, C::kYrotation, C::kZrotation},
       24,
       true,
       {0, -1.5, 0}},
  };
  ASSERT_EQ(m.joints.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const BvhJoint& j = m.joints[i];
    const Expected& e = expected[i];
    EXPECT_EQ(j.name, e.name);
    EXPECT_EQ(j.parent, e.parent) << e.name;
    EXPECT_EQ(j.offset, e.offset) << e.name;
    EXPECT_EQ(j.channels, e.channels) << e.name;
    EXPECT_EQ(j.first_channel, e.first) << e.name;
    EXPECT_EQ(j.has_end_site, e.end) << e.name;
    EXPECT_EQ(j.end_site, e.end_site) << e.name;
  }
  EXPECT_EQ(m.channel_count(), 30u);
  EXPECT_EQ(m.end_site_count(), 2u);
  ASSERT_EQ(m.values.size(), 30u);
  EXPECT_EQ(m.values[3], 90);
  EXPECT_EQ(m.values[4], -3.50835e-15);
  EXPECT_EQ(m.values[9], 0);
  EXPECT_TRUE(std::signbit(m.values[9]));  // "-0" stays -0.0
  EXPECT_EQ(m.values[10], -1.31542e-47);
  EXPECT_EQ(m.values[29], 18);
  expect_round_trip(m);
}

TEST(BvhReader, LineEndingsTabsAndNumberSpellings) {
  // CRLF in the hierarchy, LF in the motion (CMU 94_01), tabs after the colons (Bandai Namco),
  // trailing spaces, blank lines, a missing leading zero, '+', exponents, -0.
  const std::string text =
      "HIERARCHY\r\n"
      "ROOT Hips\r\n"
      "{\r\n"
      "\tOFFSET .5 -.25 +1.5 \r\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation \r\n"
      "\tJOINT Spine\n"
      "\t{\r\n"
      "\t\tOFFSET 0.00000 1e-05 -0\t\r\n"
      "\t\tCHANNELS 3 Zrotation Yrotation Xrotation\r\n"
      "\t\tEnd site\r\n"  // lower-case "site" also occurs
      "\t\t{\r\n"
      "\t\t\tOFFSET 1E+2 2.5e-3 5.\r\n"
      "\t\t}\r\n"
      "\t}\r\n"
      "}\r\n"
      "MOTION\r\n"
      "Frames:\t2\n"
      "Frame Time:\t.0083333\n"
      "\n"
      "-30.1840 12.9578 14.9131 .0083 1e-05 -0 +1.5 -.5 0.0000 \t\n"
      "   \n"
      "-0.0000 1.31542e-47 7 2 3 4 5E-1 -1.25e+2 60\r\n"
      "\n"
      "\n";
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front());
  const BvhMotion& m = r.value();
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[0].offset, (Vec3d{0.5, -0.25, 1.5}));
  EXPECT_EQ(m.joints[0].channels, (std::vector<C>{C::kXposition, C::kYposition, C::kZposition,
                                                  C::kZrotation, C::kYrotation, C::kXrotation}));
  EXPECT_EQ(m.joints[1].name, "Spine");
  EXPECT_EQ(m.joints[1].offset, (Vec3d{0, 1e-05, 0}));
  EXPECT_TRUE(std::signbit(m.joints[1].offset[2]));
  EXPECT_TRUE(m.joints[1].has_end_site);
  EXPECT_EQ(m.joints[1].end_site, (Vec3d{100, 0.0025, 5}));
  EXPECT_EQ(m.frame_count, 2u);
  EXPECT_EQ(m.frame_time, 0.0083333);
  const std::vector<double> expected = {-30.1840, 12.9578, 14.9131, 0.0083, 1e-05,       -0.0,
                                        1.5,      -0.5,    0.0,     -0.0,   1.31542e-47, 7,
                                        2,        3,       4,       0.5,    -125,        60};
  ASSERT_EQ(m.values.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i)
    EXPECT_TRUE(same_bits(m.values[i], expected[i])) << i << ": " << m.values[i];
  expect_round_trip(m);
}

TEST(BvhReader, ZeroFramesIsValid) {
  const std::string text = small_with(17, "Frames: 0").substr(0, small().find("1 2 3"));
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(r.value().frame_count, 0u);
  EXPECT_TRUE(r.value().values.empty());
  EXPECT_EQ(r.value().channel_count(), 9u);
  expect_round_trip(r.value());
}

TEST(BvhReader, SeveralRootsAreSeveralTrees) {
  const std::string text = lines({
      "HIERARCHY",
      "ROOT A",
      "{",
      "OFFSET 1 2 3",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "}",
      "ROOT B",
      "{",
      "OFFSET 4 5 6",
      "CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation",
      "End Site",
      "{",
      "OFFSET 0 1 0",
      "}",
      "}",
      "MOTION",
      "Frames: 1",
      "Frame Time: 0.5",
      "1 2 3 4 5 6 7 8 9",
  });
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  const BvhMotion& m = r.value();
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[0].parent, -1);
  EXPECT_EQ(m.joints[1].parent, -1);
  EXPECT_EQ(m.joints[1].name, "B");
  EXPECT_EQ(m.joints[1].first_channel, 3u);
  EXPECT_TRUE(m.joints[1].has_end_site);
  expect_round_trip(m);
}

TEST(BvhReader, NameIsTheRestOfTheLineAndABraceMayShareIt) {
  const std::string text = lines({
      "\xEF\xBB\xBF  HIERARCHY",  // UTF-8 BOM and spaces before the keyword
      "ROOT Left Hip joint  \t",
      "{",
      "OFFSET 0 0 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "JOINT Knee{",
      "OFFSET 0 -1 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "}",
      "}",
      "MOTION",
      "Frames: 0",
      "Frame Time: 1",
  });
  EXPECT_TRUE(looks_like_bvh(bytes(text)));
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  ASSERT_EQ(r.value().joints.size(), 2u);
  EXPECT_EQ(r.value().joints[0].name, "Left Hip joint");
  EXPECT_EQ(r.value().joints[1].name, "Knee");
  expect_round_trip(r.value());
}

// Japanese tools write joint names in Shift-JIS (CP932): they are read into UTF-8 and counted
// (the cli says so); a UTF-8 name stays as it is (not counted), and bytes neither encoding reads
// become U+FFFD. Bytes written out by hand: 下半身 = 89 BA 94 BC 90 67, 左ひざ = 8D B6 82 D0 82 B4.
// Before, the names stayed raw bytes (not UTF-8: no bone table could know them).
TEST(BvhReader, ShiftJisJointNamesAreReadAsUtf8) {
  const std::string text = lines({
      "HIERARCHY",
      "ROOT \x89\xBA\x94\xBC\x90\x67",
      "{",
      "OFFSET 0 0 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "JOINT \x8D\xB6\x82\xD0\x82\xB4",
      "{",
      "OFFSET 0 -1 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "}",
      "JOINT \xE5\x8F\xB3\xE3\x81\xB2\xE3\x81\x96",  // 右ひざ in UTF-8
      "{",
      "OFFSET 0 -1 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "}",
      "JOINT bad\x81",  // a lone CP932 lead byte at the end: neither encoding
      "{",
      "OFFSET 0 -1 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "}",
      "}",
      "MOTION",
      "Frames: 0",
      "Frame Time: 1",
  });
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  ASSERT_EQ(r.value().joints.size(), 4u);
  EXPECT_EQ(r.value().joints[0].name, "\xE4\xB8\x8B\xE5\x8D\x8A\xE8\xBA\xAB");  // 下半身
  EXPECT_EQ(r.value().joints[1].name, "\xE5\xB7\xA6\xE3\x81\xB2\xE3\x81\x96");  // 左ひざ
  EXPECT_EQ(r.value().joints[2].name, "\xE5\x8F\xB3\xE3\x81\xB2\xE3\x81\x96");  // 右ひざ, as written
  EXPECT_EQ(r.value().joints[3].name, "bad\xEF\xBF\xBD");
  EXPECT_EQ(r.value().names_shift_jis, 3u);
  EXPECT_TRUE(warnings.empty());
  Warnings w2;
  auto plain = read(lines({"HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0", "CHANNELS 3 Xrotation Yrotation Zrotation",
                           "}", "MOTION", "Frames: 0", "Frame Time: 1"}),
                    w2);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain.value().names_shift_jis, 0u);
}

TEST(BvhReader, AWholeFileOnOneLine) {
  const std::string text =
      "HIERARCHY ROOT a { OFFSET 0 0 0 CHANNELS 3 Xrotation Yrotation Zrotation End Site { OFFSET "
      "0 1 0 } } MOTION Frames: 2 Frame Time: 1 1 2 3 4 5 6";
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().joints.at(0).name, "a");
  EXPECT_EQ(r.value().joints.at(0).end_site, (Vec3d{0, 1, 0}));
  EXPECT_EQ(r.value().values, (std::vector<double>{1, 2, 3, 4, 5, 6}));
  // One line of 6 values for frames of 3: read as a stream, with a warning naming line 1.
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].line, 1u);
}

TEST(BvhReader, LooksLikeBvh) {
  EXPECT_TRUE(looks_like_bvh(bytes("HIERARCHY\nROOT")));
  EXPECT_TRUE(looks_like_bvh(bytes("\r\n\t HIERARCHY")));
  EXPECT_TRUE(looks_like_bvh(bytes("\xEF\xBB\xBFHIERARCHY")));
  EXPECT_FALSE(looks_like_bvh(bytes("hierarchy")));
  EXPECT_FALSE(looks_like_bvh(bytes("HIERARCH")));
  EXPECT_FALSE(looks_like_bvh(bytes("")));
  EXPECT_FALSE(looks_like_bvh(bytes("Vocaloid Motion Data 0002")));
}

// ---- errors: each names the line of the offending token ----

TEST(BvhReaderError, NotABvhFile) {
  expect_error("Vocaloid Motion Data 0002", 1, "HIERARCHY", "expected HIERARCHY");
  expect_error("", 1, "HIERARCHY", "the end of the file");
  expect_error(small_with(2, "JOINT Hips"), 2, "HIERARCHY", "expected ROOT");
}

TEST(BvhReaderError, UnknownTokenSaysWhatWasExpected) {
  expect_error(small_with(8, "\t\tOffset 0 10 0"), 8, "HIERARCHY",
               "expected OFFSET in joint 'Chest', found 'Offset' (keywords are case-sensitive)");
  expect_error(small_with(9, "\t\tCHANNEL 3 Zrotation Yrotation Xrotation"), 9, "HIERARCHY",
               "expected CHANNELS");
  expect_error(small_with(6, "\tBONE Chest"), 6, "HIERARCHY",
               "expected JOINT, End Site or '}' in joint 'Hips', found 'BONE'");
  expect_error(small_with(10, "\t\tEnd Point"), 10, "HIERARCHY", "expected 'Site' after 'End'");
  expect_error(small_with(16, "MOTON"), 16, "HIERARCHY", "expected MOTION or another ROOT");
  expect_error(small_with(3, ""), 4, "HIERARCHY", "expected '{' after ROOT Hips, found 'OFFSET'");
  expect_error(small_with(2, "ROOT"), 2, "HIERARCHY", "expected a joint name after ROOT");
  expect_error(small_with(8, "\t\tOFFSET 0 ten 0"), 8, "HIERARCHY", "found 'ten'");
  expect_error(small_with(8, "\t\tOFFSET 0 10"), 9, "HIERARCHY", "found 'CHANNELS'");
  expect_error(small_with(12, "\t\t\tOFFSET 0 nan 0"), 12, "HIERARCHY", "found 'nan'");
}

TEST(BvhReaderError, UnbalancedBraces) {
  // The last '}' missing: the file ends... no, MOTION is read as a token inside joint Hips.
  expect_error(small_with(15, ""), 16, "HIERARCHY",
               "expected JOINT, End Site or '}' in joint 'Hips', found 'MOTION'");
  // Cut after the hierarchy's inner joint: the end of the file inside two open joints.
  const std::string cut = lines({"HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
                                 "CHANNELS 3 Xrotation Yrotation Zrotation", "JOINT Chest", "{",
                                 "OFFSET 0 1 0", "CHANNELS 3 Xrotation Yrotation Zrotation"});
  expect_error(cut, 10, "HIERARCHY", "unbalanced braces: the file ends inside joint 'Chest' (2");
  expect_error(small_with(16, "}"), 16, "HIERARCHY", "unbalanced braces: '}' after root 'Hips'");
  expect_error(small_with(13, "\t\tJOINT Hand"), 13, "HIERARCHY",
               "expected '}' closing the End Site of joint 'Chest', found 'JOINT'");
  // Braces touching each other or a number are still tokens of their own, so "0}}" closes the
  // End Site and Chest, line 13 closes Hips and line 14's brace has nothing left to close.
  expect_error(small_with(12, "\t\t\tOFFSET 0 5 0}}"), 14, "HIERARCHY",
               "unbalanced braces: '}' after root 'Hips'");
  Warnings warnings;
  auto r =
      read(small_with({{12, "\t\t\tOFFSET 0 5 0}}}"}, {13, ""}, {14, ""}, {15, ""}}), warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().joints.size(), 2u);
}

TEST(BvhReaderError, ChannelsLine) {
  expect_error(small_with(9, "\t\tCHANNELS 4 Zrotation Yrotation Xrotation Xposition"), 9,
               "HIERARCHY", "CHANNELS count 4 in joint 'Chest': expected 3 or 6");
  expect_error(small_with(9, "\t\tCHANNELS 7 Zrotation Yrotation Xrotation"), 9, "HIERARCHY",
               "CHANNELS count 7");
  expect_error(small_with(9, "\t\tCHANNELS 0"), 9, "HIERARCHY", "CHANNELS count 0");
  expect_error(small_with(9, "\t\tCHANNELS three Zrotation Yrotation Xrotation"), 9, "HIERARCHY",
               "found 'three'");
  expect_error(small_with(9, "\t\tCHANNELS 3 Zrotation Wrotation Xrotation"), 9, "HIERARCHY",
               "expected channel name 2 of 3");
  expect_error(small_with(9, "\t\tCHANNELS 3 Zrotation Yrotation zrotation"), 9, "HIERARCHY",
               "found 'zrotation'");
  expect_error(small_with(9, "\t\tCHANNELS 3 Zrotation Yrotation"), 10, "HIERARCHY",
               "expected channel name 3 of 3");
  expect_error(small_with(9, "\t\tCHANNELS 3 Zrotation Yrotation Xrotation Xposition"), 9,
               "HIERARCHY", "followed by more channel names");
  expect_error(small_with(9, "\t\tCHANNELS 3 Zrotation Yrotation Zrotation"), 9, "HIERARCHY",
               "lists Zrotation twice");
}

TEST(BvhReaderError, FramesLine) {
  expect_error(small_with(17, "Frame: 2"), 17, "MOTION", "expected 'Frames:' after MOTION");
  expect_error(small_with(17, "Frames:"), 18, "MOTION", "expected the frame count");
  expect_error(small_with(17, "Frames: -2"), 17, "MOTION", "is negative");
  expect_error(small_with(17, "Frames: 2.5"), 17, "MOTION", "is not a whole number");
  expect_error(small_with(17, "Frames: two"), 17, "MOTION", "found 'two'");
  expect_error(small_with(17, "Frames: 99999999999999999999999"), 17, "MOTION", "too large");
  const std::string no_motion = small().substr(0, small().find("MOTION"));
  expect_error(no_motion, 16, "HIERARCHY", "found the end of the file");
}

TEST(BvhReaderError, FrameTimeLine) {
  expect_error(small_with(18, "Frame Time: 0"), 18, "MOTION", "must be greater than 0");
  expect_error(small_with(18, "Frame Time: -0.033"), 18, "MOTION", "must be greater than 0");
  expect_error(small_with(18, "Frame Time: nan"), 18, "MOTION", "found 'nan'");
  expect_error(small_with(18, "Frame Time: inf"), 18, "MOTION", "found 'inf'");
  expect_error(small_with(18, "Frame Time: 1e999"), 18, "MOTION", "found '1e999'");
  expect_error(small_with(18, "Frame Time: fast"), 18, "MOTION", "found 'fast'");
  expect_error(small_with(18, "FrameTime: 0.03"), 18, "MOTION", "expected 'Frame Time:'");
  expect_error(small_with(18, "Frame Rate: 30"), 18, "MOTION", "expected 'Time:'");
}

TEST(BvhReaderError, ValueThatIsNotANumber) {
  expect_error(small_with(20, "10 11 12 13 abc 15 16 17 18"), 20, "MOTION",
               "expected a finite number (at most 1e9 in size) for frame 1, value 5 of 9 (joint 'Hips' Xrotation), "
               "found 'abc'");
  expect_error(small_with(19, "1 2 3 4 5 6 7 8 nan"), 19, "MOTION", "found 'nan'");
  expect_error(small_with(19, "1 2 3 4 5 6 7 8 -inf"), 19, "MOTION", "found '-inf'");
  expect_error(small_with(19, "1 2 3 4 5 6 7 8 1e400"), 19, "MOTION", "found '1e400'");
  // A glitch written as a huge number is damage (see kMaxValue); 1e9 itself is still read.
  expect_error(small_with(19, "1e300 2 3 4 5 6 7 8 9"), 19, "MOTION", "found '1e300'");
  expect_error(small_with(19, "1 2 3 4 5 6 7 8 -1.5e9"), 19, "MOTION", "found '-1.5e9'");
  {
    Warnings w;
    auto r = read(small_with(19, "1e9 2 3 4 5 6 7 8 -1e9"), w);
    ASSERT_TRUE(r.ok()) << describe(r.error());
    EXPECT_EQ(r.value().values.front(), 1e9);
  }
  expect_error(small_with(19, "1 2 3 1.5x 5 6 7 8 9"), 19, "MOTION", "found '1.5x'");
  expect_error(small_with(19, "1 2 3 1,5 5 6 7 8 9"), 19, "MOTION", "found '1,5'");
  expect_error(small_with(19, "1 2 3 +-4 5 6 7 8 9"), 19, "MOTION", "found '+-4'");
  expect_error(small_with(19, "1 2 3 0x10 5 6 7 8 9"), 19, "MOTION", "found '0x10'");
}

TEST(BvhReaderError, FewerValuesThanFramesTimesChannels) {
  expect_error(small_with(20, "10 11 12 13 14 15 16 17"), 20, "MOTION",
               "the file ends after 17 of the 18 values that Frames: 2 x 9 channels needs (in "
               "frame 1, value 9 of 9 (joint 'Chest' Xrotation)); line 20 has 8 values, not 9");
  // Trailing spaces give the bytes that 27 values could fill, so the values are read and the
  // error names the line of the last one, not the blank lines after it.
  const std::string padded = small_with(17, "Frames: 3") + std::string(40, ' ') + "\n\n  \n";
  expect_error(padded, 20, "MOTION", "after 18 of the 27 values");
  // Too few bytes for the values at all: caught at the Frames line before anything is read.
  expect_error(small_with(17, "Frames: 3"), 17, "MOTION",
               "Frames: 3 with 9 values per frame cannot fit: each value needs at least 2 bytes "
               "and only 46 bytes follow (room for at most 2 frames); the data holds 18 values");
}

// ---- warnings: the motion is kept ----

TEST(BvhReaderWarning, ExtraValuesAfterTheLastFrameAreIgnored) {
  Warnings warnings;
  auto r = read(small() + "19 20 21 22 23 24 25 26 27\n28\n\n", warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().frame_count, 2u);
  EXPECT_EQ(r.value().values.size(), 18u);
  EXPECT_EQ(r.value().values.back(), 18);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].section, "MOTION");
  EXPECT_EQ(warnings[0].line, 21u);
  EXPECT_NE(warnings[0].what.find("10 value(s) after the last of the 2 frames"), std::string::npos)
      << warnings[0].what;
}

TEST(BvhReaderWarning, ZeroFramesWithDataLinesWarns) {
  Warnings warnings;
  auto r = read(small_with(17, "Frames: 0"), warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_TRUE(r.value().values.empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].line, 19u);
  EXPECT_NE(warnings[0].what.find("18 value(s)"), std::string::npos) << warnings[0].what;
}

TEST(BvhReaderWarning, ShortLineWhenTheTotalWorksOutIsAWarning) {
  // Frame 0 wrapped over lines 19-20: the stream of values still fills both frames exactly.
  const std::string text = small_with(19, "1 2 3 4 5 6\n7 8 9");
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().values,
            (std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18}));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].section, "MOTION");
  EXPECT_EQ(warnings[0].line, 19u);
  EXPECT_EQ(warnings[0].offset, text.find("1 2 3 4 5 6"));
  EXPECT_NE(warnings[0].what.find("line 19 has 6 values but a frame has 9"), std::string::npos)
      << warnings[0].what;
  EXPECT_NE(warnings[0].what.find("(2 line(s) like this)"), std::string::npos) << warnings[0].what;
}

TEST(BvhReaderWarning, DuplicateNamesAndASecondEndSite) {
  const std::string text = lines({
      "HIERARCHY",
      "ROOT Hips",
      "{",
      "OFFSET 0 0 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "JOINT Hips",
      "{",
      "OFFSET 0 1 0",
      "CHANNELS 3 Xrotation Yrotation Zrotation",
      "End Site",
      "{",
      "OFFSET 0 1 0",
      "}",
      "End Site",
      "{",
      "OFFSET 0 2 0",
      "}",  // line 14: ignored, the first is kept
      "}",
      "}",
      "MOTION",
      "Frames: 1",
      "Frame Time: 0.1",
      "1 2 3 4 5 6",
  });
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().joints[1].end_site, (Vec3d{0, 1, 0}));
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_EQ(warnings[0].line, 6u);
  EXPECT_NE(warnings[0].what.find("'Hips' is used by joints 0 and 1"), std::string::npos)
      << warnings[0].what;
  EXPECT_EQ(warnings[1].line, 14u);
  EXPECT_NE(warnings[1].what.find("second End Site"), std::string::npos) << warnings[1].what;
}

// ---- hostile input ----

TEST(BvhReaderHostile, HugeFrameCountErrorsBeforeAllocating) {
  // 999999999999 x 9 doubles would be 72 TB: the bound on the bytes left must stop it first.
  expect_error(small_with(17, "Frames: 999999999999"), 17, "MOTION",
               "Frames: 999999999999 with 9 values per frame cannot fit");
  expect_error(small_with(17, "Frames: 18446744073709551615"), 17, "MOTION", "cannot fit");
}

TEST(BvhReaderHostile, EveryPrefixIsAnErrorOrAMotion) {
  const std::string text = small();
  for (std::size_t n = 0; n <= text.size(); ++n) {
    Warnings warnings;
    auto r = read(std::string_view(text).substr(0, n), warnings);
    if (r.ok()) {
      const BvhMotion& m = r.value();
      EXPECT_EQ(m.values.size(), m.frame_count * m.channel_count()) << n;
    } else {
      EXPECT_FALSE(r.error().what.empty()) << n;
      EXPECT_LE(r.error().offset, n) << n;
    }
  }
}

TEST(BvhReaderHostile, EveryByteFlipIsAnErrorOrAMotion) {
  const std::string text = small();
  for (std::size_t i = 0; i < text.size(); ++i) {
    for (const char c : {'\0', '{', '}', ' ', '\n', '-', '9', 'e', '\xFF'}) {
      std::string t = text;
      t[i] = c;
      Warnings warnings;
      auto r = read(t, warnings);
      if (r.ok()) {
        EXPECT_EQ(r.value().values.size(), r.value().frame_count * 9) << i;
      }
    }
  }
}

TEST(BvhReaderHostile, DeepNestingNeitherRecursesNorBlowsUpTheWriter) {
  constexpr int kDepth = 20000;
  std::string text = "HIERARCHY\n";
  for (int i = 0; i < kDepth; ++i) {
    text += i == 0 ? "ROOT j\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n"
                   : "JOINT j\n{\nOFFSET 0 1 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n";
  }
  text += std::string(kDepth, '}');  // "}}}}": braces are tokens even when they touch
  text += "\nMOTION\nFrames: 0\nFrame Time: 1\n";
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error());
  EXPECT_EQ(r.value().joints.size(), static_cast<std::size_t>(kDepth));
  EXPECT_EQ(r.value().joints.back().parent, kDepth - 2);
  ASSERT_EQ(warnings.size(), 1u);  // one duplicate-name warning for all 19999 repeats
  EXPECT_NE(warnings[0].what.find("19999 joint(s)"), std::string::npos) << warnings[0].what;
  const std::string written = write_bvh(r.value());
  // Indentation is capped at 64 tabs; uncapped, this would be about 1.2 GB of tabs.
  EXPECT_LT(written.size(), 500u * kDepth);
  Warnings again_warnings;
  auto again = read(written, again_warnings);
  ASSERT_TRUE(again.ok()) << describe(again.error());
  EXPECT_EQ(again.value().joints.size(), static_cast<std::size_t>(kDepth));
}

// ---- writer ----

TEST(BvhWriter, StandardLayout) {
  Warnings warnings;
  auto r = read(small_with(18, "Frame Time: 0.033333300") + "", warnings);
  ASSERT_TRUE(r.ok());
  BvhMotion m = r.value();
  m.values[0] = -0.0;
  m.values[1] = 0.1;
  m.values[2] = 1e-05;
  m.values[3] = 123456789.125;
  const std::string expected = lines({
      "HIERARCHY",
      "ROOT Hips",
      "{",
      "\tOFFSET 0 0 0",
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
      "\tJOINT Chest",
      "\t{",
      "\t\tOFFSET 0 10 0",
      "\t\tCHANNELS 3 Zrotation Yrotation Xrotation",
      "\t\tEnd Site",
      "\t\t{",
      "\t\t\tOFFSET 0 5 0",
      "\t\t}",
      "\t}",
      "}",
      "MOTION",
      "Frames: 2",
      "Frame Time: 0.0333333",
      "-0 0.1 1e-05 123456789.125 5 6 7 8 9",
      "10 11 12 13 14 15 16 17 18",
  });
  EXPECT_EQ(write_bvh(m), expected);
}

TEST(BvhWriter, ShortestNumbersReadBackBitForBit) {
  Warnings warnings;
  auto r = read(small(), warnings);
  ASSERT_TRUE(r.ok());
  BvhMotion m = r.value();
  // Values a reader takes (at most 1e9 in size: beyond is damage, bvh.cc kMaxValue), with the
  // spellings that are hard to write shortest: subnormals, 17 significant digits, -0.
  const double tricky[] = {0.1 + 0.2,
                           1.0 / 3.0,
                           5e-324,
                           2.2250738585072014e-308,
                           999999999.99999988,
                           -1.31542e-47,
                           83.315683,
                           -0.0,
                           1e9,
                           123456789.01234568,
                           0.0083333,
                           900719925.4740993,
                           -1e-7,
                           3.5527136788005009e-15,
                           -1e9,
                           1e-5,
                           100,
                           0.025};
  for (std::size_t i = 0; i < m.values.size(); ++i) m.values[i] = tricky[i];
  m.joints[1].offset = {0.1 + 0.2, -0.0, 1e-300};
  m.frame_time = 1.0 / 120.0;
  expect_round_trip(m);
}

TEST(BvhWriter, HandBuiltMotionsAreWrittenSafely) {
  // Joint 0 is a child of joint 1, joint 3's parent does not exist, and the values hold one and
  // a half frames: the writer writes root 1, then 0, reorders each row to match, drops joint 3
  // and writes one frame.
  BvhMotion m;
  const std::vector<C> rot = {C::kXrotation, C::kYrotation, C::kZrotation};
  m.joints = {{"child", 1, {0, 1, 0}, rot, 0, true, {0, 2, 0}},
              {"root", -1, {0, 0, 0}, rot, 3, false, {}},
              {"root2", -1, {5, 0, 0}, rot, 6, false, {}},
              {"orphan", 7, {0, 0, 0}, rot, 9, false, {}}};
  m.frame_count = 2;
  m.frame_time = 0.5;
  m.values = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};
  const std::string text = write_bvh(m);
  Warnings warnings;
  auto r = read(text, warnings);
  ASSERT_TRUE(r.ok()) << describe(r.error()) << "\n" << text;
  const BvhMotion& back = r.value();
  ASSERT_EQ(back.joints.size(), 3u);
  EXPECT_EQ(back.joints[0].name, "root");
  EXPECT_EQ(back.joints[1].name, "child");
  EXPECT_EQ(back.joints[1].parent, 0);
  EXPECT_TRUE(back.joints[1].has_end_site);
  EXPECT_EQ(back.joints[2].name, "root2");
  EXPECT_EQ(back.frame_count, 1u);
  EXPECT_EQ(back.values, (std::vector<double>{4, 5, 6, 1, 2, 3, 7, 8, 9}));

  BvhMotion empty;
  EXPECT_EQ(write_bvh(empty), "HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0\n");
}

// ---- real files (MANIFEST.tsv) ----

BvhMotion read_real(const std::filesystem::path& path) {
  const std::vector<std::uint8_t> data = test::slurp(path);
  Warnings warnings;
  auto r = read_bvh(data, warnings);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : describe(r.error(), path.string()));
  if (!r.ok()) return {};
  EXPECT_TRUE(warnings.empty()) << describe(warnings.front(), path.string());
  EXPECT_TRUE(looks_like_bvh(data));
  return std::move(r).value();
}

std::size_t count_order(const BvhMotion& m, std::vector<C> order, bool skip_root = true) {
  std::size_t n = 0;
  for (std::size_t i = skip_root ? 1 : 0; i < m.joints.size(); ++i)
    n += m.joints[i].channels == order;
  return n;
}

const std::vector<C> kXYZ = {C::kXposition, C::kYposition, C::kZposition};
std::vector<C> with_position(std::vector<C> rot) {
  std::vector<C> out = kXYZ;
  out.insert(out.end(), rot.begin(), rot.end());
  return out;
}
const std::vector<C> kYXZ = {C::kYrotation, C::kXrotation, C::kZrotation};
const std::vector<C> kZYX = {C::kZrotation, C::kYrotation, C::kXrotation};
const std::vector<C> kZXY = {C::kZrotation, C::kXrotation, C::kYrotation};

TEST(BvhRealFile, PerfumeATest) {
  ODORU_REAL_FILE(path, "bvh/perfume_A_test.bvh");
  const BvhMotion m = read_real(path);
  ASSERT_EQ(m.joints.size(), 23u);
  EXPECT_EQ(m.end_site_count(), 5u);
  EXPECT_EQ(m.channel_count(), 72u);
  EXPECT_EQ(m.frame_count, 1300u);
  EXPECT_EQ(m.frame_time, 0.025);
  EXPECT_EQ(m.values.size(), 1300u * 72u);
  EXPECT_EQ(m.joints[0].name, "Hips");
  EXPECT_EQ(m.joints[0].parent, -1);
  EXPECT_EQ(m.joints[0].channels, with_position(kYXZ));
  EXPECT_EQ(count_order(m, kYXZ), 22u);
  EXPECT_EQ(m.joints[1].name, "Chest");
  EXPECT_EQ(m.joints[1].offset, (Vec3d{0.0, 10.678932, 0.006280}));
  // Frame 0, file line 140: "0.000000 83.315683 0.000000 0.000000 -5.826342 0.000000 ..."
  const std::vector<double> first = {0.0, 83.315683, 0.0, 0.0, -5.826342, 0.0};
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(m.values[i], first[i]) << i;
  // The last line begins "-0.038799 81.696138" and ends "0.264750".
  const std::span<const double> last = m.frame(1299);
  EXPECT_EQ(last[0], -0.038799);
  EXPECT_EQ(last[1], 81.696138);
  EXPECT_EQ(last[71], 0.264750);
  for (const BvhJoint& j : m.joints) {
    if (j.name == "RightWrist") {
      EXPECT_TRUE(j.has_end_site);
      EXPECT_EQ(j.end_site, (Vec3d{-16.348058, 0.0, 0.0}));
    }
  }
}

TEST(BvhRealFile, CmuStefangMixedOrders) {
  ODORU_REAL_FILE(path, "bvh/cmu_94_01_stefang.bvh");
  const BvhMotion m = read_real(path);
  ASSERT_EQ(m.joints.size(), 31u);
  EXPECT_EQ(m.channel_count(), 96u);
  EXPECT_EQ(m.frame_count, 3602u);
  EXPECT_EQ(m.frame_time, 0.0083333);  // written ".0083333"
  EXPECT_EQ(m.end_site_count(), 7u);
  EXPECT_EQ(m.joints[0].channels, with_position(kZYX));
  EXPECT_EQ(count_order(m, kZYX), 18u);
  EXPECT_EQ(count_order(m, kZXY), 12u);
  EXPECT_EQ(m.values[0], -30.1840);
  EXPECT_EQ(m.values[3], -175.8700);
  EXPECT_EQ(m.joints[2].name, "LeftHip");
  EXPECT_EQ(m.joints[2].offset, (Vec3d{1.28366, -1.58472, 0.87544}));
}

TEST(BvhRealFile, ViconSixChannelsEverywhere) {
  ODORU_REAL_FILE(path, "bvh/vicon_6ch_all_joints.bvh");
  const BvhMotion m = read_real(path);
  ASSERT_EQ(m.joints.size(), 32u);
  EXPECT_EQ(m.channel_count(), 192u);
  EXPECT_EQ(m.frame_count, 600u);
  EXPECT_EQ(m.frame_time, 0.0166667);
  EXPECT_EQ(m.end_site_count(), 7u);
  EXPECT_EQ(m.joints[0].name, "daito");
  EXPECT_EQ(m.joints[1].name, "Solving");
  EXPECT_EQ(m.joints[1].parent, 0);
  EXPECT_EQ(m.joints[2].name, "Hips");
  EXPECT_EQ(m.joints[2].parent, 1);
  EXPECT_EQ(count_order(m, with_position(kZXY), false), 32u);
  // "0 0 0 90 -3.50835e-15 90 0 0 0 -0 -1.31542e-47 -0 ..."
  EXPECT_EQ(m.values[4], -3.50835e-15);
  EXPECT_TRUE(std::signbit(m.values[9]));
  EXPECT_EQ(m.values[10], -1.31542e-47);
}

TEST(BvhRealFile, BandaiNamcoWalks) {
  ODORU_REAL_FILE(happy_path, "bvh/bn1_walk_happy_001.bvh");
  ODORU_REAL_FILE(normal_path, "bvh/bn1_walk_normal_001.bvh");
  const BvhMotion happy = read_real(happy_path);
  const BvhMotion normal = read_real(normal_path);
  for (const BvhMotion* m : {&happy, &normal}) {
    ASSERT_EQ(m->joints.size(), 22u);
    EXPECT_EQ(m->channel_count(), 132u);
    EXPECT_EQ(m->end_site_count(), 5u);
    EXPECT_EQ(m->frame_time, 0.0333333);
    EXPECT_EQ(m->joints[0].name, "joint_Root");
    EXPECT_EQ(count_order(*m, with_position(kZXY), false), 22u);
  }
  EXPECT_EQ(happy.frame_count, 213u);
  EXPECT_EQ(normal.frame_count, 195u);
  EXPECT_EQ(happy.values[13], 5.1072e-06);
  EXPECT_TRUE(std::signbit(happy.values[5]));  // "-0"
}

TEST(BvhRealFile, XiaNeutral) {
  ODORU_REAL_FILE(path, "bvh/xia_neutral_01_000.bvh");
  const BvhMotion m = read_real(path);
  ASSERT_EQ(m.joints.size(), 31u);
  EXPECT_EQ(m.channel_count(), 96u);
  EXPECT_EQ(m.frame_count, 327u);
  EXPECT_EQ(m.frame_time, 0.008333);
  EXPECT_EQ(m.end_site_count(), 7u);
  EXPECT_EQ(m.joints[0].channels, with_position(kZYX));
  EXPECT_EQ(count_order(m, kZYX), 30u);
  EXPECT_EQ(m.values[0], 27.276810);
}

TEST(BvhRealFile, EveryFileRoundTripsBitForBit) {
  const char* files[] = {"bvh/perfume_A_test.bvh",       "bvh/cmu_94_01_stefang.bvh",
                         "bvh/vicon_6ch_all_joints.bvh", "bvh/bn1_walk_happy_001.bvh",
                         "bvh/bn1_walk_normal_001.bvh",  "bvh/xia_neutral_01_000.bvh"};
  for (const char* f : files) {
    ODORU_REAL_FILE(path, f);
    SCOPED_TRACE(f);
    const BvhMotion m = read_real(path);
    ASSERT_FALSE(m.joints.empty());
    expect_round_trip(m);
  }
}

}  // namespace
}  // namespace odoru::formats
