// Debian's three.js r111 (libjs-three), embedded at build time by cli/embed_three.cmake: the
// scripts an `odoru preview` page runs, in order (three.min.js, mmdparser, TGALoader, MMDLoader,
// CCDIKSolver, MMDAnimationHelper, OrbitControls).
#pragma once

#include <string>
#include <vector>

namespace odoru::cli {

struct ThreeScript {
  const char* name;  // path inside /usr/share/javascript/three
  std::string text;  // the file's bytes
};

const std::vector<ThreeScript>& three_scripts();

}  // namespace odoru::cli
