#pragma once
// Windows of joint positions, the feature network's input: fixed length at the model's fps,
// metres, relative to the window's first root position and rotated about the up axis so the
// first frame's hip line points along +x (heading-normalised). Shorter clips are padded by
// repeating their last pose, as Action2Motion does.
#include <string>
#include <vector>

namespace motion::eval {

// Joint world positions of one clip: frames x joints x 3, metres.
struct PositionClip {
  std::string trial, label;
  int frames = 0, joints = 0;
  std::vector<float> values;
  const float* frame(int f) const { return values.data() + static_cast<size_t>(f) * joints * 3; }
};

// Which joints define the root and the heading, and which axis is up.
struct WindowFrame {
  int root = 0, left_hip = -1, right_hip = -1;
  int up_axis = 1;
};

// Normalised windows, all of one length: count x length x joints x 3.
struct WindowSet {
  int length = 0, joints = 0;
  std::vector<float> values;
  std::vector<int> label;            // index into the caller's label list, -1 when unlabelled
  std::vector<std::string> trial;    // source trial of each window
  int count() const { return static_cast<int>(label.size()); }
  const float* window(int i) const { return values.data() + static_cast<size_t>(i) * length * joints * 3; }
  void append(const WindowSet& other);  // same length and joints, else InvalidArgument
};

// Translates and rotates one window (length x joints x 3) in place.
void normalize_window(const WindowFrame& frame, int length, int joints, float* window);

// Appends to `out` the window of `clip` starting at `start`, padded with the last pose past the
// clip's end. Throws InvalidArgument for a start outside the clip or mismatched joints.
void append_window(const PositionClip& clip, int start, const WindowFrame& frame, int label,
                   WindowSet& out);

// Every window start 0, stride, 2*stride, ... that begins a full window, or just 0 for a clip
// shorter than `length` (padded).
std::vector<int> window_starts(int clip_frames, int length, int stride);

}  // namespace motion::eval
