// BVH reader: any hierarchy, any channels per joint, spaces or tabs, any float syntax.
#include <algorithm>
#include <cmath>
#include <charconv>
#include <vector>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/text_scan.h"

namespace motion {
namespace {

// Tokens across lines, for the HIERARCHY part and the MOTION header.
class TokenStream {
 public:
  TokenStream(const std::string& text, const std::string& name) : lines_(text, name), tokens_("") {}
  bool next(std::string_view& token) {
    while (!tokens_.next(token)) {
      std::string_view line;
      if (!lines_.next(line)) return false;
      tokens_ = Tokens(line);
    }
    return true;
  }
  std::string_view expect(const char* what) {
    std::string_view t;
    if (!next(t)) lines_.fail(std::string("unexpected end of file, expected ") + what);
    return t;
  }
  double number(const char* what) {
    const std::string_view t = expect(what);
    auto v = parse_double(t);
    if (!v) lines_.fail(std::string("expected ") + what + ", got '" + std::string(t) + "'");
    return *v;
  }
  std::string_view rest_of_line() const { return tokens_.rest(); }
  Lines& lines() { return lines_; }
  [[noreturn]] void fail(const std::string& problem) const { lines_.fail(problem); }

 private:
  Lines lines_;
  Tokens tokens_;
};

bool parse_channel(std::string_view t, Channel& c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (t == names[i]) {
      c = static_cast<Channel>(i);
      return true;
    }
  return false;
}

std::array<double, 3> read_offset(TokenStream& ts) {
  const std::string_view t = ts.expect("OFFSET");
  if (t != "OFFSET") ts.fail("expected OFFSET, got '" + std::string(t) + "'");
  return {ts.number("an OFFSET x value"), ts.number("an OFFSET y value"), ts.number("an OFFSET z value")};
}

void read_hierarchy(TokenStream& ts, Skeleton& sk) {
  std::string_view t = ts.expect("HIERARCHY");
  if (t != "HIERARCHY") ts.fail("expected HIERARCHY, got '" + std::string(t) + "'");
  t = ts.expect("ROOT");
  if (t != "ROOT") ts.fail("expected ROOT, got '" + std::string(t) + "'");
  // Iterative so a deeply nested file cannot overflow the stack.
  std::vector<int> open;  // joints whose '}' is pending
  int parent = -1;
  bool start_joint = true;
  for (;;) {
    if (start_joint) {
      const std::string name(ts.expect("a joint name"));
      if (name == "{") ts.fail("missing joint name");
      if (sk.find(name) >= 0) ts.fail("duplicate joint name '" + name + "'");
      if (ts.expect("'{'") != "{") ts.fail("expected '{' after joint " + name);
      Joint j;
      j.name = name;
      j.parent = parent;
      j.offset = read_offset(ts);
      t = ts.expect("CHANNELS");
      if (t != "CHANNELS") ts.fail("expected CHANNELS for joint " + name + ", got '" + std::string(t) + "'");
      const std::string_view nt = ts.expect("a channel count");
      auto n = parse_int(nt);
      if (!n || *n < 0 || *n > 6) ts.fail("bad channel count '" + std::string(nt) + "' for joint " + name + " (0 to 6)");
      for (long long i = 0; i < *n; ++i) {
        const std::string_view ct = ts.expect("a channel name");
        Channel c;
        if (!parse_channel(ct, c)) ts.fail("unknown channel '" + std::string(ct) + "' for joint " + name);
        if (std::find(j.channels.begin(), j.channels.end(), c) != j.channels.end())
          ts.fail("channel " + std::string(ct) + " repeated for joint " + name);
        j.channels.push_back(c);
      }
      sk.joints.push_back(std::move(j));
      parent = static_cast<int>(sk.joints.size()) - 1;
      open.push_back(parent);
      start_joint = false;
      continue;
    }
    t = ts.expect("JOINT, End Site or '}'");
    if (t == "JOINT") {
      start_joint = true;
    } else if (t == "End") {
      if (ts.expect("Site") != "Site") ts.fail("expected 'End Site'");
      if (ts.expect("'{'") != "{") ts.fail("expected '{' after End Site");
      Joint& j = sk.joints[parent];
      if (j.has_end_site) ts.fail("second End Site in joint " + j.name);
      j.has_end_site = true;
      j.end_site = read_offset(ts);
      if (ts.expect("'}'") != "}") ts.fail("expected '}' closing End Site of " + j.name);
    } else if (t == "}") {
      open.pop_back();
      if (open.empty()) return;
      parent = open.back();
    } else if (t == "ROOT") {
      ts.fail("a second ROOT is not supported");
    } else if (t == "MOTION") {
      ts.fail("MOTION before the hierarchy is closed: unbalanced braces ('}' missing for " +
              sk.joints[open.back()].name + ")");
    } else {
      ts.fail("expected JOINT, End Site or '}', got '" + std::string(t) + "'");
    }
  }
}

}  // namespace

Motion parse_bvh(const std::string& text, const std::string& name, double unit_metres) {
  check_text(text, name);
  if (!(unit_metres > 0) || !std::isfinite(unit_metres))
    throw InvalidArgument("unit_metres must be positive, got " + std::to_string(unit_metres));
  TokenStream ts(text, name);
  Motion m;
  m.skeleton.unit_metres = unit_metres;
  read_hierarchy(ts, m.skeleton);
  std::string_view t;
  if (!ts.next(t)) ts.fail("missing MOTION section");
  if (t == "}") ts.fail("unbalanced braces: '}' after the ROOT joint is closed");
  if (t != "MOTION") ts.fail("expected MOTION, got '" + std::string(t) + "'");
  t = ts.expect("Frames:");
  if (t != "Frames:") ts.fail("expected 'Frames:', got '" + std::string(t) + "'");
  const std::string_view ft = ts.expect("a frame count");
  auto frames = parse_int(ft);
  if (!frames || *frames < 0 || *frames > 1'000'000'000) ts.fail("bad frame count '" + std::string(ft) + "'");
  if (ts.expect("'Frame Time:'") != "Frame" || ts.expect("'Frame Time:'") != "Time:") ts.fail("expected 'Frame Time:'");
  const double dt = ts.number("a frame time");
  if (!(dt > 0)) ts.fail("frame time must be positive, got " + std::to_string(dt));
  m.frame_time = dt;
  if (!trim(ts.rest_of_line()).empty()) ts.fail("unexpected text after the frame time");

  const int channels = m.skeleton.channel_count();
  Lines& lines = ts.lines();
  const int frames_line = lines.line_no();
  // Reserve no more than the remaining text can hold (each value takes >= 2 bytes), so a
  // lying Frames: count cannot cause a giant allocation.
  const size_t cap = lines.remaining() / 2 + 1;
  m.values.reserve(std::min(static_cast<size_t>(*frames) * std::max(channels, 1), cap));
  std::string_view line;
  long long read = 0;
  while (lines.next(line)) {
    if (trim(line).empty()) continue;
    if (read == *frames)
      lines.fail("more frame lines than 'Frames: " + std::to_string(*frames) + "'");
    const char* p = line.data();
    const char* end = p + line.size();
    int n = 0;
    for (;;) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p == end) break;
      const char* tok = p;
      while (p < end && *p != ' ' && *p != '\t' && *p != '\r') ++p;
      if (n == channels)
        lines.fail("frame " + std::to_string(read + 1) + " has more than the " + std::to_string(channels) + " values the channels need");
      double v = 0;
      const char* q = tok;
      if (*q == '+') ++q;
      auto [pe, ec] = std::from_chars(q, p, v);
      if (ec != std::errc() || pe != p || q == p)
        lines.fail("frame " + std::to_string(read + 1) + ": '" + std::string(tok, p - tok) + "' is not a number");
      if (!std::isfinite(v))
        lines.fail("frame " + std::to_string(read + 1) + ": non-finite value '" + std::string(tok, p - tok) + "'");
      m.values.push_back(v);
      ++n;
    }
    if (n != channels)
      lines.fail("frame " + std::to_string(read + 1) + " has " + std::to_string(n) + " values, the channels need " + std::to_string(channels));
    ++read;
  }
  if (read != *frames)
    lines.fail_at(std::max(lines.line_no(), frames_line), "truncated: 'Frames: " + std::to_string(*frames) +
                  "' but the file holds " + std::to_string(read) + " frames");
  m.frames = static_cast<int>(read);
  return m;
}

Motion read_bvh(const std::string& path, double unit_metres) {
  return parse_bvh(read_file(path), path, unit_metres);
}

}  // namespace motion
