#include "model/eval/motion_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/generate/foot_lock.h"

namespace motion::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / M_PI;

int find_any(const Skeleton& sk, std::initializer_list<const char*> names, const char* what) {
  for (const char* n : names)
    if (int j = sk.find(n); j >= 0) return j;
  std::string tried;
  for (const char* n : names) tried += (tried.empty() ? "" : ", ") + std::string(n);
  throw InvalidArgument(std::string("evaluation: the skeleton has no ") + what + " joint (looked for " + tried + ")");
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return kNaN;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p / 100 * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  return percentile(std::move(v), 50);
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : kNaN;
}

struct V3 {
  double x[3];
};
V3 at(const BodyTrack& tr, int t, int p) {
  const float* q = tr.point(t, p);
  return {{q[0], q[1], q[2]}};
}

// The two frames a speed at frame t differs: backward (t-1, t), forward (0, 1) at frame 0.
std::pair<int, int> step_frames(const BodyTrack& tr, int t) {
  return t > 0 ? std::pair{t - 1, t} : std::pair{0, std::min(1, tr.frames - 1)};
}
V3 sub(const V3& a, const V3& b) { return {{a.x[0] - b.x[0], a.x[1] - b.x[1], a.x[2] - b.x[2]}}; }
double norm(const V3& a) { return std::sqrt(a.x[0] * a.x[0] + a.x[1] * a.x[1] + a.x[2] * a.x[2]); }

// The per-frame geometry every metric reads: heights above ground, facing, posture.
struct Frames {
  const BodyTrack& tr;
  const BodyPoints& bp;
  const Ground& ground;
  int up, a, b;  // up axis and the two horizontal axes

  Frames(const BodyTrack& t, const BodyPoints& p, const Ground& g)
      : tr(t), bp(p), ground(g), up(p.up_axis), a((p.up_axis + 1) % 3), b((p.up_axis + 2) % 3) {}
  double height(int t, int p) const { return tr.point(t, p)[up] - ground.height[p]; }
  double horizontal(const V3& v) const { return std::hypot(v.x[a], v.x[b]); }
  // Facing from the hip line: up x (right hip - left hip), horizontal, as (a, b) components.
  void facing(int t, double& fa, double& fb) const {
    const V3 h = sub(at(tr, t, bp.right_hip), at(tr, t, bp.left_hip));
    // up x h for a right-handed (a, b, up) cycle: (a, b) <- (-h_b, h_a)
    fa = -h.x[b];
    fb = h.x[a];
    const double n = std::hypot(fa, fb);
    if (n > 0) fa /= n, fb /= n;
  }
  double heading(int t) const {
    double fa, fb;
    facing(t, fa, fb);
    return std::atan2(fb, fa);
  }
  double hand_shoulder(int t) const {
    return 0.5 * (tr.point(t, bp.left_hand)[up] - tr.point(t, bp.left_shoulder)[up] + tr.point(t, bp.right_hand)[up] -
                  tr.point(t, bp.right_shoulder)[up]);
  }
  double lean(int t) const {
    const V3 v = sub(at(tr, t, bp.neck), at(tr, t, bp.root));
    double fa, fb;
    facing(t, fa, fb);
    return std::atan2(v.x[a] * fa + v.x[b] * fb, v.x[up]) * kRadToDeg;
  }
  double hip_height(int t) const { return tr.point(t, bp.root)[up] - ground.floor; }
  double speed(int t, int p) const {  // m/s
    const auto [t0, t1] = step_frames(tr, t);
    return norm(sub(at(tr, t1, p), at(tr, t0, p))) * tr.fps;
  }
  double horizontal_speed(int t, int p) const {
    const auto [t0, t1] = step_frames(tr, t);
    return horizontal(sub(at(tr, t1, p), at(tr, t0, p))) * tr.fps;
  }
  double foot_height(int t, int side) const {
    double h = std::numeric_limits<double>::infinity();
    for (int p : bp.foot[side]) h = std::min(h, height(t, p));
    return h;
  }
};

double wrap(double radians) { return std::remainder(radians, 2 * M_PI); }

// The first frame holding a non-finite coordinate, or frames.
int finite_prefix(const BodyTrack& tr) {
  for (int t = 0; t < tr.frames; ++t)
    for (int i = 0; i < tr.points * 3; ++i)
      if (!std::isfinite(tr.values[static_cast<size_t>(t) * tr.points * 3 + i])) return t;
  return tr.frames;
}

// Windows [start, start + length) of a motion of `frames`: back to back, or the whole motion as one
// when it is shorter than a window but at least a quarter as long (the real mb runs last 1.1-1.5 s).
std::vector<int> window_starts_of(int frames, int length) {
  std::vector<int> s;
  for (int t = 0; t + length <= frames; t += length) s.push_back(t);
  if (s.empty() && frames >= 0.25 * length && frames >= 4) s.push_back(0);
  return s;
}

void feet_metrics(const Frames& f, int T, const MetricOptions& o, std::map<std::string, double>& m) {
  std::vector<double> lowest(T);
  double contact_feet = 0, skate = 0, low = 0;
  int skate_n = 0, low_n = 0, airborne = 0;
  for (int t = 0; t < T; ++t) {
    lowest[t] = std::min(f.foot_height(t, 0), f.foot_height(t, 1));
    if (lowest[t] >= o.contact_height) ++airborne;
    for (int side = 0; side < 2; ++side) {
      bool foot_down = false;
      for (int p : f.bp.foot[side]) {
        if (f.height(t, p) >= o.contact_height) continue;
        const double slide = f.horizontal_speed(t, p);
        low += slide, ++low_n;
        if (f.speed(t, p) < o.contact_speed) {
          foot_down = true;
          skate += slide;
          ++skate_n;
        }
      }
      contact_feet += foot_down;
    }
  }
  m["contact_fraction"] = contact_feet / (2.0 * T);
  m["skating_mps"] = skate_n ? skate / skate_n : kNaN;
  // Whatever its speed: a foot point low enough to touch the ground that slides fast is skating
  // too (skating_mps, held to slow points, cannot see a 2.7 m/s glide).
  m["skating_low_mps"] = low_n ? low / low_n : kNaN;
  m["hover_m"] = median(lowest);
  m["airborne_fraction"] = static_cast<double>(airborne) / T;
}

void smoothness_metrics(const Frames& f, int T, std::map<std::string, double>& m) {
  const double fps = f.tr.fps;
  double acc = 0, jerk = 0;
  long acc_n = 0, jerk_n = 0;
  for (int t = 1; t + 1 < T; ++t)
    for (int j = 0; j < f.bp.joints; ++j) {
      const float *p0 = f.tr.point(t - 1, j), *p1 = f.tr.point(t, j), *p2 = f.tr.point(t + 1, j);
      double a2 = 0, j2 = 0;
      const float* p3 = t + 2 < T ? f.tr.point(t + 2, j) : nullptr;
      for (int c = 0; c < 3; ++c) {
        const double d2 = double(p2[c]) - 2.0 * p1[c] + p0[c];
        a2 += d2 * d2;
        if (p3) {
          const double d3 = double(p3[c]) - 3.0 * p2[c] + 3.0 * p1[c] - p0[c];
          j2 += d3 * d3;
        }
      }
      acc += std::sqrt(a2);
      ++acc_n;
      if (p3) jerk += std::sqrt(j2), ++jerk_n;
    }
  m["acceleration_mps2"] = acc_n ? acc / acc_n * fps * fps : kNaN;
  m["jerk_mps3"] = jerk_n ? jerk / jerk_n * fps * fps * fps : kNaN;
}

void path_metrics(const Frames& f, int T, const MetricOptions& o, std::map<std::string, double>& m) {
  const double fps = f.tr.fps;
  std::vector<double> step(T, 0.0);  // horizontal root displacement into frame t
  for (int t = 1; t < T; ++t) step[t] = f.horizontal(sub(at(f.tr, t, f.bp.root), at(f.tr, t - 1, f.bp.root)));
  const double path = std::accumulate(step.begin(), step.end(), 0.0);
  m["root_speed_mps"] = T > 1 ? path / (T - 1) * fps : kNaN;
  // Straightness: net displacement over path length, in windows stepped by a quarter window.
  const int W = std::min(T, std::max(2, static_cast<int>(std::lround(o.path_window_s * fps))));
  std::vector<double> ratios;
  for (int s = 0; s + W <= T; s += std::max(1, W / 4)) {
    double len = 0;
    for (int t = s + 1; t < s + W; ++t) len += step[t];
    const double net = f.horizontal(sub(at(f.tr, s + W - 1, f.bp.root), at(f.tr, s, f.bp.root)));
    ratios.push_back(len > 1e-3 ? net / len : 0.0);  // a body that goes nowhere is not straight
  }
  m["straightness"] = mean_of(ratios);
  double abs_turn = 0, net_turn = 0;
  for (int t = 1; t < T; ++t) {
    const double d = wrap(f.heading(t) - f.heading(t - 1));
    abs_turn += std::abs(d);
    net_turn += d;
  }
  m["abs_turn_dps"] = T > 1 ? abs_turn / (T - 1) * fps * kRadToDeg : kNaN;
  m["net_turn_dps"] = T > 1 ? net_turn / (T - 1) * fps * kRadToDeg : kNaN;
}

void gait_and_freeze_metrics(const Frames& f, int T, const MetricOptions& o, std::map<std::string, double>& m) {
  const double fps = f.tr.fps;
  const int W = std::max(2, static_cast<int>(std::lround(o.gait_window_s * fps)));
  std::vector<double> steps, phases;
  int windows = 0, anti = 0, frozen = 0;
  for (int s : window_starts_of(T, W)) {
    const int n = std::min(W, T - s);
    std::vector<double> left(n), right(n);
    double speed = 0;
    for (int t = 0; t < n; ++t) {
      left[t] = f.foot_height(s + t, 0);
      right[t] = f.foot_height(s + t, 1);
      for (int j = 0; j < f.bp.joints; ++j) speed += body_speed(f.tr, s + t, j, f.bp.root);
    }
    speed /= static_cast<double>(n) * std::max(1, f.bp.joints - 1);  // the root's own is 0
    const Gait g = window_gait(left, right, fps);
    ++windows;
    steps.push_back(g.step_hz);
    phases.push_back(g.phase_deg);
    anti += std::isfinite(g.phase_deg) && g.phase_deg >= o.anti_phase_deg;
    frozen += o.real_joint_speed > 0 && speed < o.freeze_ratio * o.real_joint_speed;
  }
  m["step_hz"] = median(steps);
  m["phase_deg"] = median(phases);
  m["anti_phase_share"] = windows ? static_cast<double>(anti) / windows : kNaN;
  m["frozen_share"] = windows ? static_cast<double>(frozen) / windows : kNaN;
  m["frozen"] = frozen > 0;
}

void posture_metrics(const Frames& f, int T, const MetricOptions& o, MotionMetrics& out) {
  const double fps = f.tr.fps, seconds = T / fps;
  auto window = [&](std::string name, double a, double b) {
    PostureWindow w{std::move(name), a, b, {}};
    const int t0 = static_cast<int>(std::lround(a * fps)), t1 = std::min(T, static_cast<int>(std::lround(b * fps)));
    double hs = 0, lean = 0, hip = 0;
    for (int t = t0; t < t1; ++t) hs += f.hand_shoulder(t), lean += f.lean(t), hip += f.hip_height(t);
    const double n = std::max(1, t1 - t0);
    w.values = {{"hand_shoulder_m", hs / n}, {"lean_deg", lean / n}, {"hip_height_m", hip / n}};
    return w;
  };
  const PostureWindow all = window("all", 0, seconds);
  for (const auto& [k, v] : all.values) out.scalars[k] = v;
  for (size_t i = 0; i + 1 < o.posture_edges.size() && o.posture_edges[i] < seconds; ++i) {
    const double a = o.posture_edges[i], b = std::min(o.posture_edges[i + 1], seconds);
    if ((b - a) * fps < 1) break;
    const auto fmt = [](double x) { return std::to_string(static_cast<int>(std::lround(x))); };
    out.posture.push_back(window(fmt(a) + "-" + fmt(b) + " s", a, b));
  }
  out.posture.push_back(window("last 10%", 0.9 * seconds, seconds));
  // Drift: the last tenth against the first window.
  for (const auto& [k, v] : out.posture.back().values) out.scalars[k + "_drift"] = v - out.posture.front().values[k];
}

void health_metrics(const Frames& f, int T, int total, const MetricOptions& o, std::map<std::string, double>& m) {
  m["non_finite"] = T < total;
  m["first_non_finite_s"] = T < total ? T / f.tr.fps : kNaN;
  double extent = 0;
  for (int t = 0; t < T; ++t)
    for (int j = 1; j < f.bp.joints; ++j) extent = std::max(extent, norm(sub(at(f.tr, t, j), at(f.tr, t, f.bp.root))));
  m["max_extent_m"] = extent;
  m["exploded"] = o.real_max_extent > 0 && extent > o.explode_factor * o.real_max_extent;
}

}  // namespace

double body_speed(const BodyTrack& tr, int t, int p, int root) {
  const auto [t0, t1] = step_frames(tr, t);
  return norm(sub(sub(at(tr, t1, p), at(tr, t1, root)), sub(at(tr, t0, p), at(tr, t0, root)))) * tr.fps;
}

BodyPoints body_points_for(const Skeleton& sk) {
  BodyPoints bp;
  bp.joints = static_cast<int>(sk.joints.size());
  for (const Joint& j : sk.joints) bp.names.push_back(j.name);
  std::vector<int> end_of(sk.joints.size(), -1);
  for (size_t j = 0; j < sk.joints.size(); ++j)
    if (sk.joints[j].has_end_site) {
      end_of[j] = static_cast<int>(bp.names.size());
      bp.names.push_back(sk.joints[j].name + ".end");
    }
  bp.root = 0;
  bp.left_hip = find_any(sk, {"LeftUpLeg", "lThigh", "lfemur", "UpperLeg_L"}, "left hip");
  bp.right_hip = find_any(sk, {"RightUpLeg", "rThigh", "rfemur", "UpperLeg_R"}, "right hip");
  bp.neck = find_any(sk, {"Neck", "neck", "lowerneck"}, "neck");
  bp.left_shoulder = find_any(sk, {"LeftArm", "lShldr", "lhumerus", "UpperArm_L"}, "left shoulder");
  bp.right_shoulder = find_any(sk, {"RightArm", "rShldr", "rhumerus", "UpperArm_R"}, "right shoulder");
  bp.left_hand = find_any(sk, {"LeftHand", "lHand", "lhand", "lwrist", "Hand_L"}, "left hand");
  bp.right_hand = find_any(sk, {"RightHand", "rHand", "rhand", "rwrist", "Hand_R"}, "right hand");
  // The points the generator's foot lock holds to the ground (foot_lock.h), as track indices.
  std::array<std::vector<FootPoint>, 2> feet;
  try {
    feet = foot_points(sk);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(std::string("evaluation: ") + e.what());
  }
  for (int side = 0; side < 2; ++side)
    for (const FootPoint& p : feet[side]) bp.foot[side].push_back(p.end ? end_of[p.joint] : p.joint);
  return bp;
}

BodyKinematics::BodyKinematics(Skeleton skeleton) : skeleton_(std::move(skeleton)) {
  points_ = static_cast<int>(skeleton_.joints.size());
  for (const Joint& j : skeleton_.joints) points_ += j.has_end_site;
  frame_.resize(skeleton_.channel_count());
}

template <class T>
void BodyKinematics::append(const T* channels, std::vector<float>& out) {
  std::copy(channels, channels + frame_.size(), frame_.begin());
  forward_kinematics(skeleton_, frame_.data(), rot_, pos_);
  const std::vector<Mat3>& rot = rot_;
  const std::vector<Vec3>& pos = pos_;
  const double u = skeleton_.unit_metres;
  for (const Vec3& p : pos)
    for (double c : p) out.push_back(static_cast<float>(c * u));
  for (size_t j = 0; j < skeleton_.joints.size(); ++j) {
    const Joint& joint = skeleton_.joints[j];
    if (!joint.has_end_site) continue;
    const Vec3 d = motion::apply(rot[j], joint.end_site);
    for (int c = 0; c < 3; ++c) out.push_back(static_cast<float>((pos[j][c] + d[c]) * u));
  }
}
template void BodyKinematics::append(const float*, std::vector<float>&);
template void BodyKinematics::append(const double*, std::vector<float>&);

BodyTrack body_track(const Motion& motion) {
  BodyKinematics fk(motion.skeleton);
  BodyTrack tr{motion.fps(), motion.frames, fk.points(), {}};
  tr.values.reserve(static_cast<size_t>(motion.frames) * fk.points() * 3);
  for (int f = 0; f < motion.frames; ++f) fk.append(motion.frame(f), tr.values);
  return tr;
}

Ground estimate_ground(const std::vector<BodyTrack>& real, const BodyPoints& bp, double pct) {
  Ground g;
  const int points = real.empty() ? 0 : real.front().points;
  g.height.assign(points, 0.0);
  g.floor = std::numeric_limits<double>::infinity();
  for (int side = 0; side < 2; ++side)
    for (int p : bp.foot[side]) {
      std::vector<double> h;
      for (const BodyTrack& tr : real)
        for (int t = 0; t < tr.frames; ++t) h.push_back(tr.point(t, p)[bp.up_axis]);
      if (h.empty()) throw InvalidArgument("evaluation: no real frames to find the ground from");
      g.height[p] = percentile(std::move(h), pct);
      g.floor = std::min(g.floor, g.height[p]);
    }
  return g;
}

Gait window_gait(const std::vector<double>& left, const std::vector<double>& right, double fps) {
  const int n = static_cast<int>(std::min(left.size(), right.size()));
  Gait none{kNaN, kNaN};
  if (n < 4) return none;
  std::vector<double> l(left.begin(), left.begin() + n), r(right.begin(), right.begin() + n);
  for (auto* s : {&l, &r}) {
    const double mu = std::accumulate(s->begin(), s->end(), 0.0) / n;
    double var = 0;
    for (double& x : *s) x -= mu, var += x * x;
    if (std::sqrt(var / n) < 0.005) return none;  // a foot that does not lift: no gait to measure
  }
  // Normalised correlation of a(t) and b(t + lag) over their overlap.
  auto corr = [&](const std::vector<double>& a, const std::vector<double>& b, int lag) {
    double ab = 0, aa = 0, bb = 0;
    for (int t = std::max(0, -lag); t < n && t + lag < n; ++t) {
      ab += a[t] * b[t + lag];
      aa += a[t] * a[t];
      bb += b[t + lag] * b[t + lag];
    }
    return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0.0;
  };
  // Stride period: the first autocorrelation peak (both feet) near the highest, 0.3 to 2 s.
  const int lo = std::max(2, static_cast<int>(std::lround(0.3 * fps)));
  // Lags up to three quarters of the window: a 1.1 s run clip still shows its 0.77 s stride.
  const int hi = std::min(static_cast<int>(std::lround(2.0 * fps)), n - n / 4);
  if (hi <= lo + 1) return none;
  std::vector<double> ac(hi + 2, 0.0);
  double best = -1;
  for (int k = lo - 1; k <= hi + 1; ++k) ac[k] = 0.5 * (corr(l, l, k) + corr(r, r, k));
  for (int k = lo; k <= hi; ++k) best = std::max(best, ac[k]);
  if (best < 0.2) return none;
  int period = -1;
  for (int k = lo; k <= hi && period < 0; ++k)
    if (ac[k] >= ac[k - 1] && ac[k] >= ac[k + 1] && ac[k] >= 0.8 * best) period = k;
  if (period < 0) return none;
  // Phase: the lag within one stride at which the right foot best repeats the left.
  int lag = 0;
  double top = -2;
  for (int k = -period / 2; k <= period / 2; ++k)
    if (const double c = corr(l, r, k); c > top) top = c, lag = k;
  double phase = std::abs(360.0 * lag / period);
  if (phase > 180) phase = 360 - phase;
  return {2.0 * fps / period, phase};
}

const std::vector<std::string>& metric_names() {
  static const std::vector<std::string> names = {
      "hover_m", "contact_fraction", "skating_mps", "skating_low_mps", "airborne_fraction",
      "acceleration_mps2", "jerk_mps3", "root_speed_mps", "straightness", "abs_turn_dps",
      "net_turn_dps", "step_hz", "phase_deg", "anti_phase_share", "hand_shoulder_m",
      "lean_deg", "hip_height_m", "hand_shoulder_m_drift", "lean_deg_drift", "hip_height_m_drift",
      "frozen_share", "frozen", "exploded", "non_finite", "first_non_finite_s",
      "max_extent_m"};
  return names;
}

MotionMetrics measure(const BodyTrack& track, const BodyPoints& points, const Ground& ground, const MetricOptions& o) {
  if (track.points < points.joints || static_cast<int>(ground.height.size()) != track.points)
    throw InvalidArgument("evaluation: the track's points do not match the skeleton's or the ground's");
  MotionMetrics out;
  const int T = finite_prefix(track);
  out.frames = T;
  const Frames f(track, points, ground);
  if (T >= 4) {
    feet_metrics(f, T, o, out.scalars);
    smoothness_metrics(f, T, out.scalars);
    path_metrics(f, T, o, out.scalars);
    gait_and_freeze_metrics(f, T, o, out.scalars);
    posture_metrics(f, T, o, out);
  }
  health_metrics(f, T, track.frames, o, out.scalars);
  for (const std::string& k : metric_names()) out.scalars.emplace(k, kNaN);  // too short to measure
  return out;
}

std::map<std::string, std::vector<float>> frame_series(const BodyTrack& track, const BodyPoints& points,
                                                       const Ground& ground) {
  const Frames f(track, points, ground);
  std::map<std::string, std::vector<float>> s;
  const int T = finite_prefix(track);
  double heading = 0;
  for (int t = 0; t < T; ++t) {
    s["hand_shoulder_m"].push_back(f.hand_shoulder(t));
    s["lean_deg"].push_back(f.lean(t));
    s["hip_height_m"].push_back(f.hip_height(t));
    s["foot_m"].push_back(std::min(f.foot_height(t, 0), f.foot_height(t, 1)));
    if (t > 0) heading += wrap(f.heading(t) - f.heading(t - 1));
    s["heading_deg"].push_back(heading * kRadToDeg);
  }
  return s;
}

}  // namespace motion::eval
