// The conversion steps the retarget tests share, as the CLI runs them: a model from
// ../shared/data/mmd (or the default skeleton), and a VMD played on the model it was made for,
// turned into the canonical motion and retargeted onto another (or the same) model.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "formats/pmd.h"
#include "formats/pmx.h"
#include "formats/vmd.h"
#include "retarget/bone_map.h"
#include "retarget/mmd_skeleton.h"
#include "retarget/mmd_source.h"
#include "retarget/retarget.h"
#include "test_data.h"

namespace odoru::retarget::test {

// A PMX or PMD of ../shared/data/mmd by file name; the default skeleton for an empty name.
inline MmdSkeleton load_model(const std::string& name) {
  if (name.empty()) return default_skeleton();
  const auto bytes = odoru::test::slurp(odoru::test::shared_data() / "mmd" / name);
  formats::Warnings w;
  if (formats::looks_like_pmd(bytes)) {
    auto pmd = formats::read_pmd(bytes, w);
    EXPECT_TRUE(pmd.ok()) << name;
    return skeleton_from_pmd(pmd.value());
  }
  auto pmx = formats::read_pmx(bytes, w);
  EXPECT_TRUE(pmx.ok()) << name;
  return skeleton_from_pmx(pmx.value());
}

// `vmd` as danced by `from`, put on `to` (convert --source-model): bones with a role are
// retargeted, the others carried over by name. `mapped` receives how many bones the roles keyed.
struct VmdOnto {
  MmdSource source;
  RetargetResult result;
  std::size_t mapped = 0;
};
inline VmdOnto vmd_onto(const formats::VmdMotion& vmd, const MmdSkeleton& from, const MmdSkeleton& to) {
  VmdOnto out;
  out.source = mmd_to_canonical(vmd, from);
  assign_roles(out.source.skeleton);
  RetargetOptions options;
  options.source_on_mmd_ground = true;  // as convert does for VMD input
  out.result = retarget(out.source.skeleton, out.source.motion, to, options);
  for (std::uint8_t k : out.result.track.keyed) out.mapped += k;
  pass_through(out.source, from, to, out.result.scale * kMetresPerMmdUnit, out.result);
  return out;
}

}  // namespace odoru::retarget::test
