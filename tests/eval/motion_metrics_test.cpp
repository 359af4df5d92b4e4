// Evaluation v2's metrics on constructed motion with known answers, and on real clips.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/eval/motion_metrics.h"

namespace motion::eval {
namespace {

// A stick body of ten points: root, hips, neck, shoulders, hands, feet; y up, 30 fps.
enum P { kRoot, kLHip, kRHip, kNeck, kLShoulder, kRShoulder, kLHand, kRHand, kLFoot, kRFoot, kPoints };

BodyPoints stick_points() {
  BodyPoints bp;
  bp.joints = kPoints;
  bp.root = kRoot, bp.left_hip = kLHip, bp.right_hip = kRHip, bp.neck = kNeck;
  bp.left_shoulder = kLShoulder, bp.right_shoulder = kRShoulder, bp.left_hand = kLHand, bp.right_hand = kRHand;
  bp.foot[0] = {kLFoot};
  bp.foot[1] = {kRFoot};
  bp.names.assign(kPoints, "p");
  return bp;
}

Ground flat_ground() { return Ground{std::vector<double>(kPoints, 0.0), 0.0}; }

// The body at planar position (x, z), facing `heading` (radians from +z towards +x), feet at
// heights hl, hr, trunk leaning `lean` radians forward.
struct Pose {
  double x = 0, z = 0, heading = 0, hl = 0, hr = 0, lean = 0;
};

BodyTrack track(int frames, const std::function<Pose(int)>& pose) {
  BodyTrack tr{30, frames, kPoints, {}};
  for (int t = 0; t < frames; ++t) {
    const Pose p = pose(t);
    const double fx = std::sin(p.heading), fz = std::cos(p.heading);  // forward
    const double lx = fz, lz = -fx;                                    // left = up x forward
    auto put = [&](double side, double up, double fwd) {
      tr.values.push_back(static_cast<float>(p.x + side * lx + fwd * fx));
      tr.values.push_back(static_cast<float>(up));
      tr.values.push_back(static_cast<float>(p.z + side * lz + fwd * fz));
    };
    put(0, 1.0, 0);                                        // root
    put(0.1, 0.95, 0), put(-0.1, 0.95, 0);                 // hips
    put(0, 1.0 + 0.5 * std::cos(p.lean), 0.5 * std::sin(p.lean));  // neck
    put(0.2, 1.45, 0), put(-0.2, 1.45, 0);                 // shoulders
    put(0.25, 1.0, 0), put(-0.25, 1.0, 0);                 // hands, 0.45 m below the shoulders
    put(0.1, p.hl, 0), put(-0.1, p.hr, 0);                 // feet
  }
  return tr;
}

MotionMetrics measure_stick(const BodyTrack& tr, MetricOptions o = {}) {
  return measure(tr, stick_points(), flat_ground(), o);
}

TEST(MotionMetrics, AFootHeldThreeCentimetresUpHovers3cmAndNeverTouches) {
  const auto m = measure_stick(track(300, [](int t) { return Pose{0, t / 30.0, 0, 0.03, 0.08, 0}; }));
  EXPECT_NEAR(m.scalars.at("hover_m"), 0.03, 1e-6);
  EXPECT_NEAR(m.scalars.at("airborne_fraction"), 0.0, 1e-12);  // 3 cm is within the 5 cm contact band
  // Moving at 1 m/s: no point is slow enough for contact.
  EXPECT_EQ(m.scalars.at("contact_fraction"), 0.0);
  EXPECT_TRUE(std::isnan(m.scalars.at("skating_mps")));
  EXPECT_NEAR(m.scalars.at("root_speed_mps"), 1.0, 1e-4);
  EXPECT_NEAR(m.scalars.at("straightness"), 1.0, 1e-6);
  EXPECT_NEAR(m.scalars.at("hand_shoulder_m"), -0.45, 1e-6);
  EXPECT_NEAR(m.scalars.at("hip_height_m"), 1.0, 1e-6);
  EXPECT_NEAR(m.scalars.at("lean_deg"), 0.0, 1e-4);
  // Lifted higher, it is airborne.
  const auto up = measure_stick(track(300, [](int t) { return Pose{0, t / 30.0, 0, 0.06, 0.08, 0}; }));
  EXPECT_NEAR(up.scalars.at("airborne_fraction"), 1.0, 1e-12);
}

TEST(MotionMetrics, AStandingFootSlidingSlowlyIsInContactAndSkates) {
  // Feet on the ground, the body drifting at 0.2 m/s: contact everywhere, skating 0.2 m/s.
  const auto m = measure_stick(track(300, [](int t) { return Pose{0, 0.2 * t / 30.0, 0, 0.0, 0.01, 0}; }));
  EXPECT_NEAR(m.scalars.at("contact_fraction"), 1.0, 1e-12);
  EXPECT_NEAR(m.scalars.at("skating_mps"), 0.2, 1e-4);
}

TEST(MotionMetrics, ACircleOfRadiusRAtSpeedVTurnsVOverR) {
  const double r = 6.5, v = 1.3, fps = 30;
  const auto m = measure_stick(track(1200, [&](int t) {
    const double a = v * t / fps / r;  // angle travelled; heading follows the tangent
    return Pose{r * (1 - std::cos(a)), r * std::sin(a), a, 0, 0, 0};
  }));
  const double want = v / r * 180 / M_PI;  // deg/s
  EXPECT_NEAR(m.scalars.at("net_turn_dps"), want, 1e-3 * want);
  EXPECT_NEAR(m.scalars.at("abs_turn_dps"), want, 1e-3 * want);
  EXPECT_NEAR(m.scalars.at("root_speed_mps"), v, 1e-3);
  // Over 20 s windows the body goes 26 m around a 6.5 m circle: chord / arc = sin(2)/2 = 0.45.
  EXPECT_NEAR(m.scalars.at("straightness"), std::sin(2.0) / 2.0, 0.02);
  // The other way round turns the other way.
  const auto back = measure_stick(track(1200, [&](int t) {
    const double a = -v * t / fps / r;
    return Pose{-r * (1 - std::cos(a)), -r * std::sin(a), a + M_PI, 0, 0, 0};
  }));
  EXPECT_NEAR(back.scalars.at("net_turn_dps"), -want, 1e-3 * want);
}

TEST(MotionMetrics, ForwardLeanIsTheTrunkAngleTowardsTheFacing) {
  for (double heading : {0.0, 1.0, -2.5}) {
    const auto m = measure_stick(track(60, [&](int) { return Pose{0, 0, heading, 0, 0, 10 * M_PI / 180}; }));
    EXPECT_NEAR(m.scalars.at("lean_deg"), 10.0, 1e-3) << heading;
  }
}

TEST(MotionMetrics, LegsInPhaseGiveZeroDegreesAndAlternatingOneEighty) {
  const double stride = 1.1, fps = 30;  // s
  auto feet = [&](double shift) {
    return track(600, [&, shift](int t) {
      const double w = 2 * M_PI * t / fps / stride;
      return Pose{0, 1.4 * t / fps, 0, 0.06 * (1 + std::sin(w)), 0.06 * (1 + std::sin(w + shift)), 0};
    });
  };
  const auto together = measure_stick(feet(0)), alternating = measure_stick(feet(M_PI)),
             quarter = measure_stick(feet(M_PI / 2));
  EXPECT_NEAR(together.scalars.at("phase_deg"), 0, 12);
  EXPECT_NEAR(alternating.scalars.at("phase_deg"), 180, 12);
  EXPECT_NEAR(quarter.scalars.at("phase_deg"), 90, 12);
  EXPECT_EQ(together.scalars.at("anti_phase_share"), 0);
  EXPECT_EQ(alternating.scalars.at("anti_phase_share"), 1);
  // Two steps per stride.
  EXPECT_NEAR(alternating.scalars.at("step_hz"), 2 / stride, 0.06);
  // A pulse-like gait (short swing, long stance) alternates too: phase comes from the lag, not the shape.
  const auto pulses = measure_stick(track(600, [&](int t) {
    auto swing = [&](double p) { const double f = std::fmod(p, 1.0); return f < 0.35 ? 0.1 * std::sin(M_PI * f / 0.35) : 0.0; };
    return Pose{0, 1.4 * t / fps, 0, swing(t / fps / stride), swing(t / fps / stride + 0.5), 0};
  }));
  EXPECT_NEAR(pulses.scalars.at("phase_deg"), 180, 12);
  // Feet that never lift show no gait.
  const auto still = measure_stick(track(600, [&](int t) { return Pose{0, t / fps, 0, 0, 0, 0}; }));
  EXPECT_TRUE(std::isnan(still.scalars.at("phase_deg")));
  EXPECT_EQ(still.scalars.at("anti_phase_share"), 0);
}

TEST(MotionMetrics, NoiseRaisesJerkByTheExpectedFactor) {
  // A body moving at constant velocity has no jerk; white noise of std s on every coordinate has
  // third differences of std sqrt(20) s, whose 3-D magnitude averages sqrt(20) s * 2 sqrt(2/pi).
  const double s = 0.002, fps = 30;
  BodyTrack tr = track(3000, [&](int t) { return Pose{0, 0.1 * t / fps, 0, 0, 0, 0}; });
  EXPECT_LT(measure_stick(tr).scalars.at("jerk_mps3"), 0.5);  // float rounding of the positions
  std::mt19937_64 rng(7);
  std::normal_distribution<float> noise(0, s);
  for (float& v : tr.values) v += noise(rng);
  const double want = std::sqrt(20.0) * s * 2 * std::sqrt(2 / M_PI) * fps * fps * fps;
  EXPECT_GT(want, 300);
  EXPECT_NEAR(measure_stick(tr).scalars.at("jerk_mps3"), want, 0.03 * want);
  // Acceleration: second differences of std sqrt(6) s.
  EXPECT_NEAR(measure_stick(tr).scalars.at("acceleration_mps2"), std::sqrt(6.0) * s * 2 * std::sqrt(2 / M_PI) * fps * fps,
              0.03 * std::sqrt(6.0) * s * 2 * std::sqrt(2 / M_PI) * fps * fps);
}

TEST(MotionMetrics, AFrozenSecondHalfIsFlagged) {
  const double fps = 30;
  auto walk = [&](int t) {
    const double w = 2 * M_PI * t / fps / 1.1;
    return Pose{0, 1.4 * t / fps, 0, 0.06 * (1 + std::sin(w)), 0.06 * (1 - std::sin(w)), 0};
  };
  MetricOptions o;
  // Relative to the root only the feet move: 0.06 m x 2 pi / 1.1 s peak, 2 of the 9 non-root points.
  o.real_joint_speed = 2 * 0.06 * 2 * M_PI / 1.1 * (2 / M_PI) / 9;
  const auto moving = measure_stick(track(600, walk), o);
  EXPECT_EQ(moving.scalars.at("frozen"), 0);
  const auto halted = measure_stick(track(600, [&](int t) { return walk(std::min(t, 300)); }), o);
  EXPECT_EQ(halted.scalars.at("frozen"), 1);
  EXPECT_NEAR(halted.scalars.at("frozen_share"), 0.4, 1e-12);  // windows 12-16 s and 16-20 s of five
  // A glide: the root keeps its 1.4 m/s, the feet stop (what a world-space speed would not see).
  const auto glide = measure_stick(track(600, [&](int t) {
    Pose p = walk(std::min(t, 300));
    p.z = 1.4 * t / fps;
    return p;
  }), o);
  EXPECT_NEAR(glide.scalars.at("frozen_share"), 0.4, 1e-12);
}

TEST(MotionMetrics, NonFiniteFramesAndExplosionsAreFlagged) {
  BodyTrack tr = track(300, [](int t) { return Pose{0, t / 30.0, 0, 0, 0, 0}; });
  MetricOptions o;
  o.real_max_extent = 1.0;
  EXPECT_EQ(measure_stick(tr, o).scalars.at("exploded"), 0);
  tr.values[(200 * kPoints + kLHand) * 3 + 1] = 5;  // a hand 4 m from the root
  EXPECT_EQ(measure_stick(tr, o).scalars.at("exploded"), 1);
  tr.values[(250 * kPoints + kNeck) * 3] = NAN;
  const auto m = measure_stick(tr, o);
  EXPECT_EQ(m.scalars.at("non_finite"), 1);
  EXPECT_NEAR(m.scalars.at("first_non_finite_s"), 250 / 30.0, 1e-9);
  EXPECT_EQ(m.frames, 250);  // measured on the finite prefix
}

TEST(MotionMetrics, PostureWindowsFollowTheMotionAndDriftIsLastMinusFirst) {
  // The hands rise from -0.45 to 0 m relative to the shoulders over 60 s.
  BodyTrack tr = track(1800, [](int t) { return Pose{0, t / 30.0, 0, 0, 0, 0}; });
  for (int t = 0; t < tr.frames; ++t)
    for (int p : {kLHand, kRHand}) tr.values[(static_cast<size_t>(t) * kPoints + p) * 3 + 1] += 0.45f * t / tr.frames;
  const auto m = measure_stick(tr);
  ASSERT_EQ(m.posture.size(), 5u);  // 0-4, 4-10, 10-20, 20-60 s and the last 10%
  EXPECT_EQ(m.posture[3].name, "20-60 s");
  EXPECT_NEAR(m.posture[0].values.at("hand_shoulder_m"), -0.45 + 0.45 * 2 / 60, 1e-3);
  EXPECT_NEAR(m.posture.back().values.at("hand_shoulder_m"), -0.45 + 0.45 * 57 / 60, 1e-3);
  EXPECT_NEAR(m.scalars.at("hand_shoulder_m_drift"), 0.45 * 55 / 60, 2e-3);
}

// Real clips: the skeleton's foot points include the End Sites, and real walking scores as
// walking: on the ground, alternating, straight, upright.
TEST(MotionMetrics, RealWalksScoreAsWalking) {
  const std::string cmu = MOTION_DATA_DIR "/cmu";
  DatasetConfig c;
  c.data_root = cmu;
  c.labels = {"walk"};
  const Dataset ds = Dataset::load(c);
  const BodyPoints bp = body_points_for(ds.layout.skeleton);
  ASSERT_EQ(bp.foot[0].size(), 3u);  // LeftFoot, LeftToeBase, its End Site
  EXPECT_EQ(bp.names[bp.foot[0][2]], "LeftToeBase.end");
  std::vector<BodyTrack> tracks;
  std::vector<std::string> trials;
  int checked = 0;
  for (const FeatureClip& clip : ds.test) {
    if (clip.phase != 0) continue;
    tracks.push_back(body_track(from_features(ds.layout, clip, 1.0 / 30)));
    trials.push_back(clip.trial);
  }
  ASSERT_GE(tracks.size(), 3u);
  const Ground g = estimate_ground(tracks, bp);
  for (const BodyTrack& tr : tracks) {
    const auto m = measure(tr, bp, g, {});
    SCOPED_TRACE(trials[checked]);
    // Every clip is drawn with one skeleton's bones (the features' layout) at its own subject's hip
    // height, so a subject with longer legs stands a little in or above the ground: measured
    // -1.2 to 7.2 cm (02_02) on the mb test walks, contact 13-57%.
    EXPECT_LT(m.scalars.at("hover_m"), 0.08);
    EXPECT_GT(m.scalars.at("contact_fraction"), 0.1);
    EXPECT_LT(m.scalars.at("skating_mps"), 0.3);
    EXPECT_GT(m.scalars.at("straightness"), 0.8);
    EXPECT_LT(std::abs(m.scalars.at("lean_deg")), 15);
    EXPECT_NEAR(m.scalars.at("step_hz"), 1.9, 0.5);
    EXPECT_LT(m.scalars.at("hand_shoulder_m"), -0.3);
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(tracks.size()));
}

TEST(MotionMetrics, DazSkeletonsWithoutToeJointsUseTheFootEndSite) {
  const std::string cmu = MOTION_DATA_DIR "/cmu";
  for (const IndexRow& r : read_index(cmu + "/index.tsv")) {
    if (r.release != "daz") continue;
    const BodyPoints bp = body_points_for(read_trial(cmu, r).skeleton);
    ASSERT_EQ(bp.foot[0].size(), 2u);
    EXPECT_EQ(bp.names[bp.foot[0][0]], "lFoot");
    EXPECT_EQ(bp.names[bp.foot[0][1]], "lFoot.end");
    EXPECT_EQ(bp.names[bp.foot[1][1]], "rFoot.end");
    return;
  }
  FAIL() << "no daz row in the index";
}

TEST(MotionMetrics, MissingJointsAreNamed) {
  const Motion m = parse_bvh(
      "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n"
      "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 0\nFrame Time: 0.033\n", "tiny");
  try {
    body_points_for(m.skeleton);
    FAIL() << "no hips, no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("LeftUpLeg"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace motion::eval

namespace motion::eval {
namespace {

// Real motion passes the model bars' tests against real motion: held-out validation trials against
// held-out test trials, per label, as their files hold them, each side's median clip (the report's
// real floor). If real motion failed a bar, the bar would ask for something real motion does not do.
TEST(MotionMetrics, RealValidationTrialsPassTheRatioBarsAgainstRealTestTrials) {
  DatasetConfig c;
  c.data_root = MOTION_DATA_DIR "/cmu";
  c.validation_fraction = 0.2;
  const Dataset ds = Dataset::load(c);
  const BodyPoints bp = body_points_for(ds.layout.skeleton);
  auto tracks = [&](const std::vector<std::string>& trials, const std::string& label) {
    std::vector<BodyTrack> out;
    for (const IndexRow& r : ds.rows)
      if (std::count(trials.begin(), trials.end(), r.trial) && (label.empty() || r.label == label))
        out.push_back(body_track(resample(read_trial(c.data_root, r), c.fps, 0)));
    return out;
  };
  const Ground g = estimate_ground(tracks(ds.train_trials, ""), bp);
  // Per label and metric, the median over the clips of each split (the report's real floor).
  auto medians = [&](const std::vector<std::string>& trials, const std::string& label) {
    std::map<std::string, std::vector<double>> v;
    for (const BodyTrack& tr : tracks(trials, label))
      for (const auto& [k, x] : measure(tr, bp, g, {}).scalars)
        if (std::isfinite(x)) v[k].push_back(x);
    std::map<std::string, double> m;
    for (auto& [k, xs] : v) {
      std::sort(xs.begin(), xs.end());
      m[k] = xs.size() % 2 ? xs[xs.size() / 2] : 0.5 * (xs[xs.size() / 2 - 1] + xs[xs.size() / 2]);
    }
    return m;
  };
  for (const char* label : {"walk", "run"}) {
    SCOPED_TRACE(label);
    std::map<std::string, double> val = medians(ds.validation_trials, label), test = medians(ds.test_trials, label);
    auto ratio = [&](const char* k) { return val.at(k) / test.at(k); };
    EXPECT_LE(ratio("hover_m"), 1.5);
    EXPECT_GE(ratio("contact_fraction"), 0.6);
    EXPECT_LE(ratio("skating_mps"), 1.5);
    EXPECT_LE(ratio("jerk_mps3"), 1.5);
    EXPECT_LE(ratio("acceleration_mps2"), 1.5);
    EXPECT_NEAR(ratio("step_hz"), 1, 0.15);
    EXPECT_GE(val.at("anti_phase_share"), 0.9);
    EXPECT_GE(val.at("straightness"), 0.8);
  }
}

}  // namespace
}  // namespace motion::eval
