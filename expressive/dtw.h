// Dynamic time warping between two takes (METHOD.md section 2): the alignment the timing filters
// are learned from, and the tests' way of measuring the warp a filter applied.
//
// Sequences are matrices with one row per frame and one column per feature (a scalar knee angle
// is one column; pose_features gives whole poses). Local cost: the Euclidean distance between two
// rows. Steps: (i-1, j), (i, j-1), (i-1, j-1), each adding the cost of the cell it reaches (the
// symmetric pattern without slope weights); the path runs from (0, 0) to (n-1, m-1).
#pragma once

#include <Eigen/Core>
#include <span>
#include <utility>
#include <vector>

#include "retarget/canonical.h"

namespace odoru::expressive {

struct DtwOptions {
  // Sakoe-Chiba band: cell (i, j) is allowed when |j - i (m-1)/(n-1)| <= band (frames of the
  // second sequence around the diagonal). < 0: no band. A band too narrow to connect the corners
  // is widened to the smallest that does (1 frame plus the length difference slope allows).
  double band = -1;
  // Sakoe and Chiba's slope constraint P = 1 (symmetric, every path's weights summing to n + m):
  // a path reaches (i, j) from (i-1, j-1) (the cell's cost counted twice), or from (i-1, j-2)
  // through (i, j-1), or from (i-2, j-1) through (i-1, j) (the cell passed through counted
  // twice, the one reached once), so its slope stays within 1/2..2. Without it a still passage,
  // where every pairing costs about the same, can be crossed by a long run on one frame, which
  // reads as timing that is not there. Takes whose lengths differ by 2x or more have no such path
  // (an empty result). cost is then the weighted sum.
  bool slope_limited = false;
};

struct DtwResult {
  std::vector<std::pair<int, int>> path;  // (frame of a, frame of b), from (0, 0) to (n-1, m-1)
  double cost = 0;                         // sum of the local costs along the path (feature units)
};

// Empty path for an empty sequence or mismatched feature counts. Memory: n x (band width) doubles
// (n x m without a band), and for slope_limited as much again in local costs and a byte a cell.
DtwResult dtw(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const DtwOptions& options = {});

// The path as a time map: for each frame i of a (0..a_frames-1), the mean of the b frames the
// path pairs with it (fractional; a run of b frames on one frame of a gives its middle).
// Non-decreasing because the path is; frames the path does not reach repeat their neighbour.
std::vector<double> measured_warp(std::span<const std::pair<int, int>> path, int a_frames);

// Pose features for DTW: per frame, for each joint with weight > 0, the 9 entries of its local
// rotation matrix times sqrt(weight) (so squared distances add up weighted). Rotation matrices
// rather than quaternions: q and -q give the same row. Rows = frames, columns = 9 x joints used.
Eigen::MatrixXd pose_features(const retarget::Motion& motion, std::span<const double> weights);

// Upsamples each column by `factor` with a natural cubic spline through the samples (C2; the
// paper's x10 before DTW): (n - 1) * factor + 1 rows, row r at input frame r / factor; the
// input rows come back exactly at r = i * factor. factor < 1 or fewer than 2 rows: a copy.
Eigen::MatrixXd upsample_cubic(const Eigen::MatrixXd& samples, int factor);

}  // namespace odoru::expressive
