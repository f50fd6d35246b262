// Stage 5 of the retarget alone (retarget/planting.h): the body offset's low-pass, the gaps'
// filling, and the planner's rules for a standing, a swinging and a sliding foot, on small
// hand-made tracks whose expected values follow from the rules' statements, not from the code.
// Two TESTs of several checks each: every ctest case costs about 4 s of Wine start-up.
#include "retarget/planting.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace odoru::retarget::detail {
namespace {

// A local linear fit reproduces a straight line exactly, the ends included (a Gaussian mean
// would pull the first and last frames toward the interior by about a sigma's worth of slope).
void low_pass_keeps_a_linear_trend_whole_at_the_ends() {
  std::vector<Vec3> x;
  for (int f = 0; f < 40; ++f) x.emplace_back(0.3 * f, 1 - 0.1 * f, 2);
  const std::vector<Vec3> y = low_pass(x, 6);
  ASSERT_EQ(y.size(), x.size());
  for (std::size_t f = 0; f < x.size(); ++f) EXPECT_NEAR((y[f] - x[f]).norm(), 0, 1e-9) << "frame " << f;
}

// Inside the take (the window whole on both sides) it is the plain Gaussian mean: an impulse of 1
// at frame 20 comes out at frame 20 + k as exp(-k^2 / (2 sigma^2)) / sum_j exp(-j^2 / (2 sigma^2)),
// j over the window of 3 sigma each side.
void low_pass_is_the_gaussian_mean_inside() {
  std::vector<Vec3> x(41, Vec3::Zero());
  x[20] = Vec3(1, 0, 0);
  const double sigma = 2;
  double sum = 0;
  for (int j = -6; j <= 6; ++j) sum += std::exp(-j * j / 8.0);
  const std::vector<Vec3> y = low_pass(x, sigma);
  EXPECT_NEAR(y[20].x(), 1 / sum, 1e-12);
  EXPECT_NEAR(y[23].x(), std::exp(-9 / 8.0) / sum, 1e-12);
  EXPECT_NEAR(y[10].x(), 0, 1e-12);  // 10 frames away: outside the window
}

void fill_between_runs_linearly_and_holds_the_ends() {
  std::vector<double> v = {0, 2, 0, 0, 8, 0};
  fill_between(v, {0, 1, 0, 0, 1, 0});
  EXPECT_EQ(v, (std::vector<double>{2, 2, 4, 6, 8, 8}));
}

FootSample sample(double contact, const Vec3& planted, const Vec3& by_direction, double speed = 0) {
  FootSample x;
  x.contact = contact;
  x.planted = planted;
  x.by_direction = by_direction;
  x.source_speed = speed;
  return x;
}

constexpr double kNoCap = 1e9;  // max_drift: no limit

// One foot down at every frame, the source's ankle still at (1, 0.5, 0), while the model's ankle
// with its legs on the source's directions creeps 0.01 units per frame along +X (other
// proportions). The body takes the creep (-0.01 per frame: the low-pass keeps a ramp whole) and
// the foot's goal stays where the foot stood.
void a_standing_foot_stays_where_it_stood() {
  const std::size_t frames = 30;
  std::vector<FootSample> s(frames);
  for (std::size_t f = 0; f < frames; ++f)
    s[f] = sample(1.0, Vec3(1, 0.5, 0), Vec3(1 + 0.01 * static_cast<double>(f), 0.5, 0));
  std::vector<Vec3> body, goal(frames);
  plan_body_offset(1, frames, 30, s, kNoCap, body, goal);
  ASSERT_EQ(body.size(), frames);
  for (std::size_t f = 0; f < frames; ++f) {
    EXPECT_NEAR(goal[f].x(), 1, 1e-9) << "frame " << f;
    EXPECT_NEAR(goal[f].y(), 0.5, 1e-9) << "frame " << f;
    EXPECT_NEAR(body[f].x(), -0.01 * static_cast<double>(f), 1e-9) << "frame " << f;
  }
}

// The same standing foot while the other swings at 2 m/s, once in the air (contact 0) and once
// low enough to pass the height rule (contact 1, Xia's swinging foot): a step, not a stance, so
// the standing foot is still held (issue 11: before, the low swinging foot let the standing
// foot go at every step, and it slid with the model's ankle, 0.01 units a frame here).
void a_swinging_foot_does_not_let_the_standing_foot_go() {
  const std::size_t frames = 30;
  for (double swing_contact : {0.0, 1.0}) {
    std::vector<FootSample> s(frames * 2);
    for (std::size_t f = 0; f < frames; ++f) {
      const double t = static_cast<double>(f);
      s[f * 2] = sample(1.0, Vec3(1, 0.5, 0), Vec3(1 + 0.01 * t, 0.5, 0));
      s[f * 2 + 1] = sample(swing_contact, Vec3(0.5 * t, 0.5, 1), Vec3(0.52 * t, 0.5, 1), 2.0);
    }
    std::vector<Vec3> body, goal(frames * 2);
    plan_body_offset(2, frames, 30, s, kNoCap, body, goal);
    for (std::size_t f = 0; f < frames; ++f)
      EXPECT_NEAR(goal[f * 2].x(), 1, 1e-9) << "frame " << f << ", swinging foot's contact " << swing_contact;
  }
}

// A foot that moves at 1 m/s while down (a slide, or a take's T-pose frame) is not held, and
// moves no body: its goal is where its leg on the source's directions puts it.
void a_foot_sliding_while_down_is_not_held() {
  const std::size_t frames = 30;
  std::vector<FootSample> s(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f);
    s[f] = sample(1.0, Vec3(1 + 1.0 / 30 * t, 0.5, 0), Vec3(1 + 0.01 * t, 0.5, 0), 1.0);
  }
  std::vector<Vec3> body, goal(frames);
  plan_body_offset(1, frames, 30, s, kNoCap, body, goal);
  for (std::size_t f = 0; f < frames; ++f) {
    EXPECT_NEAR(goal[f].x(), 1 + 0.01 * static_cast<double>(f), 1e-9) << "frame " << f;
    EXPECT_NEAR(body[f].norm(), 0, 1e-12) << "frame " << f;
  }
}

// The speed rule alone: full weight up to 0.3 m/s, none from 0.6, linear between.
void the_speed_rule() {
  EXPECT_DOUBLE_EQ(standing_weight(0.8, 0.0), 0.8);
  EXPECT_DOUBLE_EQ(standing_weight(0.8, 0.3), 0.8);
  EXPECT_NEAR(standing_weight(1.0, 0.45), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(standing_weight(1.0, 0.6), 0.0);
  EXPECT_DOUBLE_EQ(standing_weight(1.0, 4.0), 0.0);
}

// A foot standing on its toe (pivot 1) whose heel lifts: the source's ankle moves +0.02 a frame
// while its toe stays, its foot (ankle -> toe) shortening by as much; the model's foot is twice
// as long, so it shortens by 0.04 a frame, and with its ankle on the source's step its toe would
// move 0.02 - 0.04 = -0.02 a frame. The goal moves the ankle so that the model's toe stays:
// +0.04 a frame (and the model's ankle on the directions stands still: the body takes it all).
void a_foot_on_its_toe_keeps_its_toe() {
  const std::size_t frames = 10;
  std::vector<FootSample> s(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f);
    s[f] = sample(1.0, Vec3(0.02 * t, 0.5, 0), Vec3(0, 0.5, 0));
    s[f].pivot = 1;
    s[f].source_foot = Vec3(0.5 - 0.02 * t, -0.3, 0);
    s[f].model_foot = Vec3(1.0 - 0.04 * t, -0.6, 0);
  }
  std::vector<Vec3> body, goal(frames);
  plan_body_offset(1, frames, 30, s, kNoCap, body, goal);
  for (std::size_t f = 0; f < frames; ++f) {
    EXPECT_NEAR(goal[f].x() + s[f].model_foot.x(), 1.0, 1e-9) << "frame " << f;  // the toe, still
    EXPECT_NEAR(body[f].x(), 0.04 * static_cast<double>(f), 1e-9) << "frame " << f;
  }
}

// Two feet down whose model ankles move apart by 0.01 units a frame (each 0.005 its own way)
// while the source's stand still: the body cannot take that (their mean is still), so each leg
// takes its foot's drift, up to max_drift (0.05 here, reached at frame 10); from there on the
// feet slide apart with the ankles, the goals held 0.05 from them. The body stays put.
void two_feet_apart_bend_the_legs_up_to_the_limit() {
  const std::size_t frames = 20;
  std::vector<FootSample> s(frames * 2);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f);
    s[f * 2] = sample(1.0, Vec3(-1, 0.5, 0), Vec3(-1 - 0.005 * t, 0.5, 0));
    s[f * 2 + 1] = sample(1.0, Vec3(1, 0.5, 0), Vec3(1 + 0.005 * t, 0.5, 0));
  }
  std::vector<Vec3> body, goal(frames * 2);
  plan_body_offset(2, frames, 30, s, 0.05, body, goal);
  for (std::size_t f = 0; f < frames; ++f) {
    const double drift = std::min(0.005 * static_cast<double>(f), 0.05);
    EXPECT_NEAR(goal[f * 2 + 1].x(), 1 + 0.005 * static_cast<double>(f) - drift, 1e-9) << "frame " << f;
    EXPECT_NEAR(goal[f * 2].x(), -1 - 0.005 * static_cast<double>(f) + drift, 1e-9) << "frame " << f;
    EXPECT_NEAR(body[f].norm(), 0, 1e-9) << "frame " << f;
  }
}

// A foot slow enough to stand for 5 frames only (1/6 s, under kMinStance) between runs of
// sliding, as an MMD walk made in place turns its foot: not held, no body moved.
void a_stance_shorter_than_the_minimum_is_not_held() {
  const std::size_t frames = 30;
  std::vector<FootSample> s(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f);
    const bool slow = f >= 10 && f < 15;
    s[f] = sample(1.0, Vec3(1, 0.5, 0), Vec3(1 + 0.01 * t, 0.5, 0), slow ? 0.0 : 1.0);
  }
  std::vector<Vec3> body, goal(frames);
  std::vector<double> stance;
  plan_body_offset(1, frames, 30, s, kNoCap, body, goal, &stance);
  ASSERT_EQ(stance.size(), frames);
  for (std::size_t f = 0; f < frames; ++f) {
    EXPECT_EQ(stance[f], 0.0) << "frame " << f;
    EXPECT_NEAR(body[f].norm(), 0, 1e-12) << "frame " << f;
  }
}

// Vertically, two feet down and still: foot 0 flat (pivot 0), its leg on the source's directions
// leaving its ankle 0.3 above its place (planted y 1.0, by_direction 1.3); foot 1 on its toe
// (pivot 1), its ankle 0.3 below where the source puts it (planted 1.5, by_direction 1.2), down
// to 1.0 standing flat. Lifting the body by foot 1's lack (0.3) would leave foot 0 0.6 above its
// place, past what its leg reaches; the body goes as high as lets foot 0 stand kHover (0.125)
// over its place, 1.0 + 0.125 - 1.3 = -0.175, and foot 1 lowers its heel to 1.2 - 0.175 = 1.025
// (above standing flat, 1.0). With both feet on their toes (a rise on tiptoe) the body rises by
// the lack, 0.3, both feet standing where the source's are.
void a_heel_up_does_not_lift_the_body_past_a_flat_foot() {
  const std::size_t frames = 30;
  for (double pivot0 : {0.0, 1.0}) {
    std::vector<FootSample> s(frames * 2);
    for (std::size_t f = 0; f < frames; ++f) {
      s[f * 2] = sample(1.0, Vec3(-1, pivot0 > 0 ? 1.6 : 1.0, 0), Vec3(-1, 1.3, 0));
      s[f * 2 + 1] = sample(1.0, Vec3(1, 1.5, 0), Vec3(1, 1.2, 0));
      for (std::size_t i = 0; i < 2; ++i) s[f * 2 + i].standing_y = 1.0;
      s[f * 2].pivot = pivot0;
      s[f * 2 + 1].pivot = 1;
    }
    std::vector<Vec3> body, goal(frames * 2);
    plan_body_offset(2, frames, 30, s, kNoCap, body, goal);
    const bool tiptoe = pivot0 > 0;
    for (std::size_t f = 0; f < frames; ++f) {
      SCOPED_TRACE(tiptoe ? "both on their toes" : "one flat");
      EXPECT_NEAR(body[f].y(), tiptoe ? 0.3 : -0.175, 1e-9) << "frame " << f;
      EXPECT_NEAR(goal[f * 2].y(), tiptoe ? 1.6 : 1.125, 1e-9) << "frame " << f;
      EXPECT_NEAR(goal[f * 2 + 1].y(), tiptoe ? 1.5 : 1.025, 1e-9) << "frame " << f;
    }
  }
}

TEST(Planting, LowPassAndGapFilling) {
  {
    SCOPED_TRACE("a line kept whole");
    low_pass_keeps_a_linear_trend_whole_at_the_ends();
  }
  {
    SCOPED_TRACE("the Gaussian mean inside");
    low_pass_is_the_gaussian_mean_inside();
  }
  {
    SCOPED_TRACE("gaps filled");
    fill_between_runs_linearly_and_holds_the_ends();
  }
}

TEST(Planting, StandingSwingingAndSlidingFeet) {
  {
    SCOPED_TRACE("a standing foot");
    a_standing_foot_stays_where_it_stood();
  }
  {
    SCOPED_TRACE("a swinging foot beside it");
    a_swinging_foot_does_not_let_the_standing_foot_go();
  }
  {
    SCOPED_TRACE("a foot sliding while down");
    a_foot_sliding_while_down_is_not_held();
  }
  {
    SCOPED_TRACE("the speed rule");
    the_speed_rule();
  }
  {
    SCOPED_TRACE("a foot on its toe");
    a_foot_on_its_toe_keeps_its_toe();
  }
  {
    SCOPED_TRACE("two feet moving apart");
    two_feet_apart_bend_the_legs_up_to_the_limit();
  }
  {
    SCOPED_TRACE("a stance too short");
    a_stance_shorter_than_the_minimum_is_not_held();
  }
  {
    SCOPED_TRACE("a heel up beside a flat foot");
    a_heel_up_does_not_lift_the_body_past_a_flat_foot();
  }
}

}  // namespace
}  // namespace odoru::retarget::detail
