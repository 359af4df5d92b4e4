#include "client/control_script.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>


namespace motion::client {
namespace {

// A finite number, the whole of `text`.
std::optional<double> number(const std::string& text) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used != text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// `text` split at `sep` (empty parts kept).
std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

void add_path(const std::string& text, const std::string& where, v1::Control& c) {
  for (const std::string& point : split(text, ';')) {
    const size_t at = point.find('@');
    const std::vector<std::string> xyz = split(point.substr(0, at), ',');
    v1::Waypoint* w = c.add_path();
    std::optional<double> v[3];
    for (size_t i = 0; i < 3 && xyz.size() == 3; ++i) v[i] = number(xyz[i]);
    if (!v[0] || !v[1] || !v[2])
      throw std::invalid_argument(where + ": waypoint '" + point + "' is not X,Y,Z[@SPEED] with finite numbers");
    w->set_x(*v[0]), w->set_y(*v[1]), w->set_z(*v[2]);
    if (at == std::string::npos) continue;
    const std::optional<double> speed = number(point.substr(at + 1));
    if (!speed) throw std::invalid_argument(where + ": waypoint '" + point + "' has no speed after '@'");
    w->set_speed_mps(*speed);
  }
}

}  // namespace

v1::Control to_control(const ControlArgs& a, const std::string& where) {
  v1::Control c;
  if (a.heading) c.set_heading_deg(*a.heading);
  if (a.speed) c.set_speed_mps(*a.speed);
  c.set_gait(a.gait);
  c.set_motion_style(a.motion_style);
  if (!a.path.empty()) add_path(a.path, where, c);
  return c;
}

std::vector<v1::TimedControl> read_control_script(const std::string& path, double fps) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("--control-script " + path + ": cannot read");
  std::vector<v1::TimedControl> out;
  double last = 0;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    std::string time_text;
    if (!(words >> time_text)) continue;
    const std::optional<double> time = number(time_text);
    if (!time || *time < 0 || *time > 1e6) throw std::invalid_argument(where + "'" + time_text + "' is not a time in seconds >= 0");
    if (*time < last) throw std::invalid_argument(where + "time " + time_text + " comes before the line before it");
    last = *time;
    ControlArgs a;
    for (std::string field; words >> field;) {
      const size_t eq = field.find('=');
      const std::string key = field.substr(0, eq), value = eq == std::string::npos ? "" : field.substr(eq + 1);
      if (eq == std::string::npos || value.empty())
        throw std::invalid_argument(where + "'" + field + "' is not field=value");
      if (key == "heading" || key == "speed") {
        const std::optional<double> v = number(value);
        if (!v) throw std::invalid_argument(where + key + "=" + value + " is not a finite number");
        (key == "heading" ? a.heading : a.speed) = v;
      } else if (key == "gait") {
        a.gait = value;
      } else if (key == "style") {
        a.motion_style = value;
      } else if (key == "path") {
        a.path = value;
      } else {
        throw std::invalid_argument(where + "unknown field '" + key + "' (heading, speed, gait, style, path)");
      }
    }
    if (a.empty()) throw std::invalid_argument(where + "no field=value after the time");
    v1::TimedControl t;
    t.set_frame(static_cast<int32_t>(std::lround(*time * fps)));
    *t.mutable_control() = to_control(a, where + "path");
    out.push_back(std::move(t));
  }
  return out;
}

void take_motion_style(std::string& style, ControlArgs& control) {
  if (style.empty() || style == "ones" || style == "current") return;
  control.motion_style = style;
  style.clear();
}

}  // namespace motion::client
