// The fast paths of `odoru inspect` (issue 14) against the full readers they stand in for:
// census_vmd must say what counting read_vmd's decoded motion says (counted here, with strings,
// the slow way), read_bvh(kSkip) what read_bvh(kKeep) says, and load_file must hold the bytes
// read_file holds — on every real file, on every prefix of them, and on damaged copies.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "formats/bvh.h"
#include "formats/file_io.h"
#include "formats/vmd.h"
#include "test_data.h"

namespace odoru::formats {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> shared_files(const char* folder, const char* extension) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(test::shared_data() / folder, ec))
    if (e.path().extension() == extension) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

template <class Keys>
std::size_t distinct(const Keys& keys) {
  std::set<std::string> names;
  for (const auto& k : keys) {
    const auto* b = reinterpret_cast<const char*>(k.name.data());
    names.emplace(b, strnlen(b, k.name.size()));
  }
  return names.size();
}

// Every field of the census against the decoded motion, and the same diagnostics.
void expect_census_matches(Bytes data, const std::string& what) {
  Warnings wr, wc;
  const auto full = read_vmd(data, wr);
  const auto census = census_vmd(data, wc);
  ASSERT_EQ(full.ok(), census.ok()) << what;
  if (!full.ok()) {
    EXPECT_EQ(full.error().what, census.error().what) << what;
    EXPECT_EQ(full.error().offset, census.error().offset) << what;
    EXPECT_EQ(full.error().problem, census.error().problem) << what;
    return;
  }
  const VmdMotion& m = full.value();
  const VmdCensus& c = census.value();
  EXPECT_EQ(c.version, m.version) << what;
  EXPECT_EQ(c.model_name, m.model_name) << what;
  EXPECT_EQ(c.bone_keys, m.bones.size()) << what;
  EXPECT_EQ(c.morph_keys, m.morphs.size()) << what;
  EXPECT_EQ(c.camera_keys, m.cameras.size()) << what;
  EXPECT_EQ(c.light_keys, m.lights.size()) << what;
  EXPECT_EQ(c.shadow_keys, m.shadows.size()) << what;
  EXPECT_EQ(c.ik_keys, m.show_ik.size()) << what;
  EXPECT_EQ(c.bones, distinct(m.bones)) << what;
  EXPECT_EQ(c.morphs, distinct(m.morphs)) << what;
  std::set<std::string> ik;
  for (const ShowIkKey& k : m.show_ik)
    for (const IkState& s : k.ik) {
      const auto* b = reinterpret_cast<const char*>(s.name.data());
      ik.emplace(b, strnlen(b, s.name.size()));
    }
  EXPECT_EQ(c.ik_states, ik.size()) << what;
  std::size_t physics_off = 0;
  for (const BoneKey& k : m.bones) physics_off += k.interpolation.bytes[2] == 0x63 && k.interpolation.bytes[3] == 0x0F;
  EXPECT_EQ(c.physics_off_keys, physics_off) << what;
  EXPECT_EQ(c.last_frame, last_frame(m)) << what;
  EXPECT_EQ(c.sections, m.sections) << what;
  ASSERT_EQ(wr.size(), wc.size()) << what;
  for (std::size_t i = 0; i < wr.size(); ++i) {
    EXPECT_EQ(wr[i].what, wc[i].what) << what;
    EXPECT_EQ(wr[i].offset, wc[i].offset) << what;
  }
}

TEST(VmdCensus, SaysWhatTheDecodedMotionSaysOnEveryRealFileAndEveryPrefix) {
  const auto files = shared_files("mmd", ".vmd");
  if (files.empty()) ODORU_SKIP_OR_FAIL("real data folder " << test::shared_data().string() << "/mmd is absent");
  std::size_t checked = 0;
  for (const fs::path& p : files) {
    const auto bytes = test::slurp(p);
    expect_census_matches(bytes, p.filename().string());
    // Prefixes: every byte of the header and the first records, then every 97th byte.
    for (std::size_t n = 0; n < bytes.size(); n += n < 400 ? 1 : 97, ++checked)
      expect_census_matches(Bytes(bytes.data(), n), p.filename().string() + " cut at " + std::to_string(n));
  }
  EXPECT_GT(checked, 3000u);
}

TEST(VmdCensus, PhysicsSwitchesAndDamagedCountsOnAHandMadeFile) {
  // Two bone keys of two names (one with physics off), then a morph count that cannot fit.
  std::vector<std::uint8_t> f(30 + 20, 0);
  const char sig[] = "Vocaloid Motion Data 0002";
  std::copy(sig, sig + 25, f.begin());
  auto u32 = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) f.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  u32(3);
  for (std::uint32_t i = 0; i < 3; ++i) {
    std::vector<std::uint8_t> key(kVmdBoneKeySize, 0);
    key[0] = i == 1 ? 'B' : 'A';  // names A, B, A: two distinct
    key[15] = static_cast<std::uint8_t>(10 * (i + 1));  // frames 10, 20, 30
    if (i == 2) {
      key[15 + 4 + 12 + 16 + 2] = 0x63;
      key[15 + 4 + 12 + 16 + 3] = 0x0F;
    }
    f.insert(f.end(), key.begin(), key.end());
  }
  u32(1000);  // 1000 morph keys in 0 bytes: dropped with a warning
  Warnings w;
  const auto c = census_vmd(f, w);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.value().bone_keys, 3u);
  EXPECT_EQ(c.value().bones, 2u);
  EXPECT_EQ(c.value().physics_off_keys, 1u);
  EXPECT_EQ(c.value().last_frame, 30u);
  EXPECT_EQ(c.value().sections, 1);
  EXPECT_EQ(c.value().morph_keys, 0u);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].problem, Problem::kCut);
  expect_census_matches(f, "hand-made");
}

// Names are compared up to their NUL, whatever follows it, over the whole 15 bytes when there
// is none, and across the 8-byte words the comparison reads: 11 keys, 7 names by hand.
TEST(VmdCensus, NamesCompareUpToTheirNulAcrossWordBoundaries) {
  std::vector<std::uint8_t> f(30 + 20, 0);
  const char sig[] = "Vocaloid Motion Data 0002";
  std::copy(sig, sig + 25, f.begin());
  const std::vector<std::string> names = {
      std::string("A\0junk", 6),              // "A"
      std::string("A\0other", 7),             // "A" again
      "ABCDEFG",                              // 7 bytes
      "ABCDEFGH",                             // 8: the first word full
      std::string("ABCDEFGH\0xyz", 12),       // the same 8 bytes, junk after the NUL
      "ABCDEFGHI",                            // 9
      "ABCDEFGHIJKLMNO",                      // 15, no NUL
      "ABCDEFGHIJKLMNP",                      // 15, differs in the last byte
      "ABCDEFGHIJKLMNO",                      // 15 again
      std::string("\0zzzz", 5),               // "" (an empty name)
      std::string("\0yyyy", 5)};              // "" again
  const std::uint32_t n = static_cast<std::uint32_t>(names.size());
  for (int i = 0; i < 4; ++i) f.push_back(static_cast<std::uint8_t>(n >> (8 * i)));
  for (std::uint32_t i = 0; i < n; ++i) {
    std::vector<std::uint8_t> key(kVmdBoneKeySize, 0);
    std::copy(names[i].begin(), names[i].end(), key.begin());
    key[15] = static_cast<std::uint8_t>(0xEE);  // the frame's first byte right after the name
    f.insert(f.end(), key.begin(), key.end());
  }
  Warnings w;
  const auto c = census_vmd(f, w);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.value().bone_keys, 11u);
  EXPECT_EQ(c.value().bones, 7u);  // A, ABCDEFG, ABCDEFGH, ABCDEFGHI, ...MNO, ...MNP, ""
  expect_census_matches(f, "names");
}

// A run long enough to be checked on two threads (70,000 bone keys): the distinct names of both
// halves counted once (n0..n299 in the first half; in the second, the odd keys' 300 + i % 200 is
// odd: 100 more; 402 with the two bad ones), and the warning for the first name that is not CP932 in file order, at its own byte:
// key 60,000 (0x81 0x20: a lead byte without its trail), not key 65,000's.
TEST(VmdCensus, LongRunsCountNamesAndWarnAsOnePassWould) {
  constexpr std::size_t kKeys = 70000, kBad1 = 60000, kBad2 = 65000;
  std::vector<std::uint8_t> f(30 + 20, 0);
  const char sig[] = "Vocaloid Motion Data 0002";
  std::copy(sig, sig + 25, f.begin());
  for (int i = 0; i < 4; ++i) f.push_back(static_cast<std::uint8_t>(kKeys >> (8 * i)));
  for (std::size_t i = 0; i < kKeys; ++i) {
    std::vector<std::uint8_t> key(kVmdBoneKeySize, 0);
    std::string name = "n" + std::to_string(i < kKeys / 2 || i % 2 == 0 ? i % 300 : 300 + i % 200);
    if (i == kBad1) name = "\x81 one";
    if (i == kBad2) name = "\x81 two";
    std::copy(name.begin(), name.end(), key.begin());
    f.insert(f.end(), key.begin(), key.end());
  }
  Warnings w;
  const auto c = census_vmd(f, w);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.value().bone_keys, kKeys);
  EXPECT_EQ(c.value().bones, 402u);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].offset, 30 + 20 + 4 + kBad1 * kVmdBoneKeySize);
  EXPECT_NE(w[0].what.find("one"), std::string::npos) << w[0].what;
  Warnings wr;
  const auto m = read_vmd(f, wr);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(wr.size(), 1u);
  EXPECT_EQ(wr[0].offset, w[0].offset);
}

TEST(BvhSkipValues, SameCountsErrorsAndWarningsAsKeepingThem) {
  const auto files = shared_files("bvh", ".bvh");
  if (files.empty()) ODORU_SKIP_OR_FAIL("real data folder " << test::shared_data().string() << "/bvh is absent");
  for (const fs::path& p : files) {
    const auto bytes = test::slurp(p);
    std::vector<std::vector<std::uint8_t>> variants{bytes};
    // Cut inside the values, one value spoiled, one line short of a value.
    variants.emplace_back(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() * 9 / 10));
    auto spoiled = bytes;
    spoiled[spoiled.size() - 5] = 'x';
    variants.push_back(spoiled);
    for (std::size_t v = 0; v < variants.size(); ++v) {
      Warnings wk, ws;
      const auto keep = read_bvh(variants[v], wk, BvhValues::kKeep);
      const auto skip = read_bvh(variants[v], ws, BvhValues::kSkip);
      const std::string what = p.filename().string() + " variant " + std::to_string(v);
      ASSERT_EQ(keep.ok(), skip.ok()) << what;
      if (!keep.ok()) {
        EXPECT_EQ(keep.error().what, skip.error().what) << what;
        EXPECT_EQ(keep.error().line, skip.error().line) << what;
        continue;
      }
      EXPECT_EQ(skip.value().frame_count, keep.value().frame_count) << what;
      EXPECT_EQ(skip.value().joints, keep.value().joints) << what;
      EXPECT_EQ(skip.value().frame_time, keep.value().frame_time) << what;
      EXPECT_TRUE(skip.value().values.empty()) << what;
      EXPECT_EQ(keep.value().values.size(), keep.value().frame_count * keep.value().channel_count()) << what;
      ASSERT_EQ(wk.size(), ws.size()) << what;
      for (std::size_t i = 0; i < wk.size(); ++i) EXPECT_EQ(wk[i].what, ws[i].what) << what;
    }
  }
}

// Variants that take the parallel pass and variants that make it give up: the same result.
TEST(BvhThreads, SameBitsErrorsAndWarningsWithAnyNumberOfChunks) {
  const auto files = shared_files("bvh", ".bvh");
  if (files.empty()) ODORU_SKIP_OR_FAIL("real data folder " << test::shared_data().string() << "/bvh is absent");
  std::size_t parallel_clean = 0;
  for (const fs::path& p : files) {
    const auto bytes = test::slurp(p);
    const std::string text(bytes.begin(), bytes.end());
    const std::size_t motion = text.find("Frame Time:");
    ASSERT_NE(motion, std::string::npos);
    const std::size_t rows = text.find('\n', motion) + 1;
    const std::size_t mid = text.find('\n', rows + (text.size() - rows) / 2) + 1;  // a frame line's start
    std::vector<std::string> variants{text};
    variants.push_back(text.substr(0, text.size() * 9 / 10));            // cut mid-frame
    variants.push_back(text.substr(0, mid) + "\n  \t\n" + text.substr(mid));  // blank lines between frames
    std::string crlf;
    for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    variants.push_back(crlf);
    std::string short_line = text;  // a value gone from the middle frame: read as one stream
    short_line.erase(mid, short_line.find(' ', mid + 1) - mid);
    variants.push_back(short_line);
    variants.push_back(text + " 1 2 3\n");  // values after the last frame
    std::string bad = text;
    bad[mid + 1] = 'q';
    variants.push_back(bad);
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const Bytes b(reinterpret_cast<const std::uint8_t*>(variants[v].data()), variants[v].size());
      Warnings w1;
      const auto one = read_bvh(b, w1, BvhValues::kKeep, 1);
      for (unsigned threads : {2u, 3u, 7u}) {
        const std::string what = p.filename().string() + " variant " + std::to_string(v) + ", " + std::to_string(threads) + " chunks";
        Warnings wn;
        const auto many = read_bvh(b, wn, BvhValues::kKeep, threads);
        ASSERT_EQ(one.ok(), many.ok()) << what;
        if (!one.ok()) {
          EXPECT_EQ(one.error().what, many.error().what) << what;
          EXPECT_EQ(one.error().offset, many.error().offset) << what;
          continue;
        }
        ASSERT_EQ(one.value().values.size(), many.value().values.size()) << what;
        EXPECT_EQ(std::memcmp(one.value().values.data(), many.value().values.data(),
                              one.value().values.size() * sizeof(double)), 0) << what;
        EXPECT_EQ(one.value().joints, many.value().joints) << what;
        ASSERT_EQ(w1.size(), wn.size()) << what;
        for (std::size_t i = 0; i < w1.size(); ++i) EXPECT_EQ(w1[i].what, wn[i].what) << what;
        parallel_clean += w1.empty();
      }
    }
  }
  EXPECT_GT(parallel_clean, 0u);
}

TEST(LoadFile, HoldsWhatReadFileHoldsAndFailsTheSameWay) {
  const fs::path dir = fs::temp_directory_path() / ("odoru-load-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::create_directories(dir);
  // Sizes around the 1 MiB line where load_file switches to pages of its own (mapped on Linux).
  for (std::size_t size : {std::size_t{0}, std::size_t{1}, std::size_t{4095}, (std::size_t{1} << 20) - 1,
                           std::size_t{1} << 20, (std::size_t{1} << 20) + 4097}) {
    std::vector<std::uint8_t> bytes(size);
    for (std::size_t i = 0; i < size; ++i) bytes[i] = static_cast<std::uint8_t>((i * 2654435761u) >> 13);
    const fs::path p = dir / (std::to_string(size) + "-bytes.bin");
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(size));
    auto loaded = load_file(p);
    ASSERT_TRUE(loaded.ok()) << size;
    ASSERT_EQ(loaded.value().size(), size);
    EXPECT_TRUE(std::equal(bytes.begin(), bytes.end(), loaded.value().data())) << size;
    FileBytes moved = std::move(loaded.value());
    EXPECT_EQ(moved.size(), size);
    EXPECT_EQ(loaded.value().size(), 0u);  // moved from
  }
  // Japanese names, a missing file, a folder.
  const fs::path jp = dir / fs::path(u8"踊る.vmd");
  std::ofstream(jp, std::ios::binary) << "abc";
  ASSERT_TRUE(load_file(jp).ok());
  EXPECT_EQ(load_file(jp).value().size(), 3u);
  EXPECT_EQ(load_file(dir / "missing.vmd").error().problem, read_file(dir / "missing.vmd").error().problem);
  EXPECT_EQ(load_file(dir / "missing.vmd").error().problem, Problem::kNoSuchFile);
  EXPECT_EQ(load_file(dir).error().problem, Problem::kIsFolder);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace odoru::formats
