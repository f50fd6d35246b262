// A model for the preview page when no model is given: odoru's default skeleton as a PMX 2.0 file
// (UTF-16LE, which three.js's mmdparser reads) whose mesh is one diamond per bone, from the bone
// to its tail, skinned to that bone. The bones, their IK chains and inherits are the skeleton's,
// so three.js plays a VMD on it exactly as on odoru's default skeleton.
#pragma once

#include <cstdint>
#include <vector>

#include "retarget/mmd_skeleton.h"

namespace odoru::cli {

std::vector<std::uint8_t> bone_mesh_pmx(const retarget::MmdSkeleton& skeleton);

}  // namespace odoru::cli
