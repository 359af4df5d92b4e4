#include "model/eval/pose_windows.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "model/data/error.h"

namespace motion::eval {

void WindowSet::append(const WindowSet& other) {
  if (other.count() == 0) return;
  if (count() == 0 && values.empty()) {
    length = other.length;
    joints = other.joints;
  }
  if (other.length != length || other.joints != joints)
    throw InvalidArgument("WindowSet::append: windows of " + std::to_string(other.length) + " x " +
                          std::to_string(other.joints) + " joints into a set of " +
                          std::to_string(length) + " x " + std::to_string(joints));
  values.insert(values.end(), other.values.begin(), other.values.end());
  label.insert(label.end(), other.label.begin(), other.label.end());
  trial.insert(trial.end(), other.trial.begin(), other.trial.end());
}

void normalize_window(const WindowFrame& f, int length, int joints, float* w) {
  // Ground-plane axes: x and z for y up (the hip line goes onto a).
  const int up = f.up_axis, a = (up + 2) % 3, b = (up + 1) % 3;
  const float origin[3] = {w[f.root * 3], w[f.root * 3 + 1], w[f.root * 3 + 2]};
  double cos_t = 1, sin_t = 0;
  if (f.left_hip >= 0 && f.right_hip >= 0) {
    // Hip line (left - right) in the ground plane, as (a, b) coordinates -> rotate onto +a.
    const double da = w[f.left_hip * 3 + a] - w[f.right_hip * 3 + a];
    const double db = w[f.left_hip * 3 + b] - w[f.right_hip * 3 + b];
    const double norm = std::hypot(da, db);
    if (norm > 1e-9) {
      cos_t = da / norm;
      sin_t = db / norm;
    }
  }
  for (int i = 0; i < length * joints; ++i) {
    float* p = w + i * 3;
    for (int k = 0; k < 3; ++k) p[k] -= origin[k];
    const double pa = p[a], pb = p[b];
    p[a] = static_cast<float>(pa * cos_t + pb * sin_t);
    p[b] = static_cast<float>(-pa * sin_t + pb * cos_t);
  }
}

void append_window(const PositionClip& clip, int start, const WindowFrame& frame, int label,
                   WindowSet& out) {
  if (out.count() == 0 && out.values.empty()) out.joints = clip.joints;
  if (clip.joints != out.joints || out.length <= 0)
    throw InvalidArgument("append_window: clip " + clip.trial + " has " + std::to_string(clip.joints) +
                          " joints, the window set " + std::to_string(out.joints) + " (length " +
                          std::to_string(out.length) + ")");
  if (start < 0 || start >= clip.frames)
    throw InvalidArgument("append_window: start " + std::to_string(start) + " outside clip " +
                          clip.trial + " of " + std::to_string(clip.frames) + " frames");
  const size_t pose = static_cast<size_t>(clip.joints) * 3;
  const size_t offset = out.values.size();
  out.values.resize(offset + pose * out.length);
  for (int t = 0; t < out.length; ++t) {
    const float* src = clip.frame(std::min(start + t, clip.frames - 1));
    std::copy(src, src + pose, out.values.begin() + offset + pose * t);
  }
  normalize_window(frame, out.length, out.joints, out.values.data() + offset);
  out.label.push_back(label);
  out.trial.push_back(clip.trial);
}

std::vector<int> window_starts(int clip_frames, int length, int stride) {
  if (length < 1 || stride < 1)
    throw InvalidArgument("window_starts: length and stride must be >= 1, got " +
                          std::to_string(length) + ", " + std::to_string(stride));
  std::vector<int> starts;
  if (clip_frames <= 0) return starts;
  if (clip_frames <= length) return {0};
  for (int s = 0; s + length <= clip_frames; s += stride) starts.push_back(s);
  return starts;
}

}  // namespace motion::eval
