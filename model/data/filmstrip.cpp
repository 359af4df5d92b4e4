#include "model/data/filmstrip.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "model/data/error.h"
#include "model/data/png_image.h"

namespace motion {

namespace {

constexpr int kCellW = 64, kCellH = 104, kMargin = 6;
constexpr double kPixelsPerMetre = 48;

// -1 left, 1 right, 0 centre, from the usual BVH naming (Left*, L*, l* with an upper-case next).
int side_of(const std::string& name) {
  auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
  if (starts("Left") || starts("left")) return -1;
  if (starts("Right") || starts("right")) return 1;
  if (name.size() > 1 && std::isupper(static_cast<unsigned char>(name[1]))) {
    if (name[0] == 'L' || name[0] == 'l') return -1;
    if (name[0] == 'R' || name[0] == 'r') return 1;
  }
  return 0;
}

}  // namespace

void write_filmstrip(const std::string& path, const std::vector<FilmstripRow>& rows,
                     const std::vector<std::string>& names, const std::vector<int>& parents,
                     int every, int per_line) {
  if (every < 1 || per_line < 1) throw InvalidArgument("filmstrip: every and per_line must be >= 1");
  const size_t J = parents.size();
  if (names.size() != J || J == 0) throw InvalidArgument("filmstrip: joint names and parents differ");
  int lines = 0, widest = 1;
  for (const auto& r : rows) {
    widest = std::max(widest, std::min(per_line, (r.frames + every - 1) / every));
    if (r.positions.size() != static_cast<size_t>(r.frames) * J * 3)
      throw InvalidArgument("filmstrip: row '" + r.title + "' has the wrong number of positions");
    lines += std::max(1, ((r.frames + every - 1) / every + per_line - 1) / per_line);
  }
  Image img(widest * kCellW + 2 * kMargin, lines * kCellH + 2 * kMargin);
  const Rgb colour[3] = {{40, 90, 220}, {30, 30, 30}, {220, 50, 40}};
  const Rgb ground = {150, 150, 150};
  int line = 0;
  for (const auto& r : rows) {
    // Side view: the horizontal axis is the direction of travel (first to last root position).
    const double* first = r.positions.data();
    const double* last = r.positions.data() + (static_cast<size_t>(r.frames) - 1) * J * 3;
    double ux = last[0] - first[0], uz = last[2] - first[2];
    const double len = std::hypot(ux, uz);
    if (len < 1e-6) ux = 1, uz = 0; else ux /= len, uz /= len;
    double floor_y = 1e9;
    for (size_t i = 1; i < r.positions.size(); i += 3) floor_y = std::min(floor_y, r.positions[i]);
    int cell = 0;
    for (int f = 0; f < r.frames; f += every, ++cell) {
      const int cx = kMargin + (cell % per_line) * kCellW + kCellW / 2;
      const int base = kMargin + (line + cell / per_line) * kCellH + kCellH - 8;
      const double* p = r.positions.data() + static_cast<size_t>(f) * J * 3;
      auto screen = [&](size_t j, double& x, double& y) {
        const double u = (p[3 * j] - p[0]) * ux + (p[3 * j + 2] - p[2]) * uz;
        x = cx + u * kPixelsPerMetre;
        y = base - (p[3 * j + 1] - floor_y) * kPixelsPerMetre;
      };
      img.line(cx - kCellW / 2 + 3, base + 1, cx + kCellW / 2 - 3, base + 1, ground, 1);
      for (int pass = 0; pass < 2; ++pass)  // centre and left first, right on top
        for (size_t j = 1; j < J; ++j) {
          if (parents[j] < 0) continue;
          const int side = side_of(names[j]);
          if ((pass == 0) != (side <= 0)) continue;
          double x0, y0, x1, y1;
          screen(parents[j], x0, y0);
          screen(j, x1, y1);
          img.line(x0, y0, x1, y1, colour[side + 1], 2);
        }
    }
    line += std::max(1, (cell + per_line - 1) / per_line);
  }
  img.write_png(path);
}

}  // namespace motion
