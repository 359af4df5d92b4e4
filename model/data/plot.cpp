#include "model/data/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "model/data/error.h"
#include "model/data/png_image.h"

namespace motion {

namespace {

constexpr int kPanelW = 480, kPanelH = 300, kPad = 8, kLine = kGlyphHeight + 4;
// Below the axis: ticks, their labels, the x label, then the legend.
constexpr int kTick = 4, kTickText = kTick + 3, kBelowAxis = kTickText + 2 * kLine + 2;
constexpr int kSwatch = 14, kLegendGap = 12;  // a legend entry: swatch and gap, name, gap
constexpr int kMaxPlots = 100, kMaxRows = 1000, kMaxLegendLines = 3;
constexpr double kLimit = 1e300;  // larger magnitudes are clamped so that spans stay finite
constexpr Rgb kInk = {30, 30, 30}, kAxis = {90, 90, 90}, kGrid = {225, 225, 225};
constexpr Rgb kGenerated = {40, 90, 220}, kReal = {220, 110, 20};

// The finite values seen, clamped to +-kLimit.
struct Range {
  double lo = 0, hi = 0;
  bool any = false;
  void add(double v) {
    if (!std::isfinite(v)) return;
    v = std::clamp(v, -kLimit, kLimit);
    lo = any ? std::min(lo, v) : v;
    hi = any ? std::max(hi, v) : v;
    any = true;
  }
};

// The range with a 5% margin each side; nothing seen or a flat range gets a span around it.
Range padded(const Range& r) {
  if (!r.any) return {0, 1, true};
  const double mid = r.lo / 2 + r.hi / 2, span = r.hi - r.lo;
  if (span <= 1e-12 * std::max({1.0, std::abs(r.lo), std::abs(r.hi)})) {
    const double half = std::abs(mid) > 1e-100 ? std::abs(mid) / 10 : 1;
    return {mid - half, mid + half, true};
  }
  return {r.lo - span / 20, r.hi + span / 20, true};
}

// Ticks at multiples of `step`; lo and hi are the axis ends.
struct Axis {
  double lo, hi, step = 0;
  std::vector<double> ticks;
};

// Ticks every `step` inside [r.lo, r.hi], the ends moved out to further ticks until there are 4.
Axis with_ticks(const Range& r, double step) {
  double k0 = std::ceil(r.lo / step), k1 = std::floor(r.hi / step);
  for (bool up = true; k1 - k0 < 3; up = !up) up ? ++k1 : --k0;
  Axis a{std::min(r.lo, k0 * step), std::max(r.hi, k1 * step), step, {}};
  for (double k = k0; k <= k1; ++k) a.ticks.push_back(k * step + 0.0);  // + 0.0 turns -0 into 0
  return a;
}

// The largest step of 1, 2 or 5 times a power of ten that puts 4-6 ticks inside the range. When
// none does (one step gives 3, the next 7), the smallest with too few, and the axis grows.
Axis make_axis(const Range& r) {
  const double e = std::floor(std::log10((r.hi - r.lo) / 5));
  double grow = 0;
  for (double p : {e + 1, e, e - 1})
    for (double m : {5.0, 2.0, 1.0}) {
      const double step = m * std::pow(10.0, p), n = std::floor(r.hi / step) - std::ceil(r.lo / step) + 1;
      if (n >= 4 && n <= 6) return with_ticks(r, step);
      if (n < 4) grow = step;
    }
  return with_ticks(r, grow);
}

// v's place from lo to hi as a pixel from p_lo to p_hi.
double to_pixel(double v, double lo, double hi, double p_lo, double p_hi) {
  return p_lo + (std::clamp(v, -kLimit, kLimit) - lo) / (hi - lo) * (p_hi - p_lo);
}

int pixel(double v) { return static_cast<int>(std::lround(v)); }

// Fixed decimals down to the step's; %g with enough digits to tell ticks apart when large or tiny.
std::string tick_label(double v, double step) {
  char buf[48];
  const int step_exp = static_cast<int>(std::floor(std::log10(step)));
  if (std::abs(v) < 1e6 && step_exp >= -6) {
    std::snprintf(buf, sizeof buf, "%.*f", std::max(0, -step_exp), v);
  } else {
    const int v_exp = v == 0 ? step_exp : static_cast<int>(std::floor(std::log10(std::abs(v))));
    std::snprintf(buf, sizeof buf, "%.*g", std::clamp(v_exp - step_exp + 1, 1, 15), v);
  }
  return buf;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// `s` cut to at most `width` pixels at `scale`, ending in ".." when cut.
std::string fit(const std::string& s, int width, int scale = 1) {
  if (text_width(s, scale) <= width) return s;
  std::string cut = s;
  while (!cut.empty() && text_width(cut + "..", scale) > width) cut.pop_back();
  return cut + "..";
}

// A title at scale 2 when it fits in `width`, else at scale 1 (cut to fit); returns its height.
int draw_title(Image& img, int x, int y, int width, const std::string& title) {
  const int scale = text_width(title, 2) <= width ? 2 : 1;
  img.text(x, y, fit(title, width, scale), kInk, scale);
  return kGlyphHeight * scale;
}

struct LegendEntry {
  std::string name;
  Rgb rgb;
  int x = 0, line = 0;
  bool swatch = true;
};

// Where the next entry on the same line may start.
int entry_end(const LegendEntry& e) { return e.x + kSwatch + text_width(e.name) + kLegendGap; }

// Bands then series flowed into lines of `width` pixels. Entries past kMaxLegendLines give way
// to a "+N more" note, so none go missing silently.
std::vector<LegendEntry> layout_legend(const LinePlot& p, int width) {
  std::vector<LegendEntry> all;
  for (const auto& b : p.bands)
    if (!b.name.empty()) all.push_back({fit(b.name, width - kSwatch), b.rgb});
  for (const auto& s : p.series)
    if (!s.name.empty()) all.push_back({fit(s.name, width - kSwatch), s.rgb});
  std::vector<LegendEntry> placed;
  int x = 0, line = 0;
  for (auto& e : all) {
    if (x > 0 && x + kSwatch + text_width(e.name) > width) x = 0, ++line;
    if (line == kMaxLegendLines) break;
    e.x = x, e.line = line;
    placed.push_back(e);
    x = entry_end(e);
  }
  if (placed.size() == all.size()) return placed;
  const int last = kMaxLegendLines - 1;
  auto more = [&] { return "+" + std::to_string(all.size() - placed.size()) + " more"; };
  auto more_x = [&] { return !placed.empty() && placed.back().line == last ? entry_end(placed.back()) : 0; };
  while (more_x() + text_width(more()) > width) placed.pop_back();
  placed.push_back({more(), kInk, more_x(), last, false});
  return placed;
}

void draw_legend(Image& img, int x0, int y0, const std::vector<LegendEntry>& legend) {
  for (const auto& e : legend) {
    const int y = y0 + e.line * kLine;
    if (e.swatch) img.fill_rect(x0 + e.x, y, kSwatch - 4, kGlyphHeight, e.rgb);
    img.text(x0 + e.x + (e.swatch ? kSwatch : 0), y, e.name, kInk);
  }
}

void check(const LinePlot& p) {
  for (const auto& s : p.series)
    if (s.x.size() != s.y.size())
      throw InvalidArgument("line plot '" + p.title + "': series '" + s.name + "' has " +
                            std::to_string(s.x.size()) + " x values but " + std::to_string(s.y.size()) +
                            " y values");
}

// One panel with its top left at (px, py).
void draw_panel(Image& img, int px, int py, const LinePlot& p) {
  Range xr, yr;
  for (const auto& s : p.series)
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) xr.add(s.x[i]), yr.add(s.y[i]);
  for (const auto& b : p.bands) yr.add(b.low), yr.add(b.high);
  const Axis xa = make_axis(padded(xr)), ya = make_axis(padded(yr));
  std::vector<std::string> x_labels, y_labels;
  int y_label_w = 0, x_label_w = 0;
  for (double t : xa.ticks) x_labels.push_back(tick_label(t, xa.step));
  for (double t : ya.ticks) y_labels.push_back(tick_label(t, ya.step));
  for (const auto& l : x_labels) x_label_w = std::max(x_label_w, text_width(l));
  for (const auto& l : y_labels) y_label_w = std::max(y_label_w, text_width(l));

  const int title_h = draw_title(img, px + kPad, py + kPad, kPanelW - 2 * kPad, p.title);
  const int left = px + kPad + y_label_w + kTickText, right = px + kPanelW - kPad - std::max(6, x_label_w / 2);
  const auto legend = layout_legend(p, kPanelW - 2 * kPad);
  const int legend_lines = legend.empty() ? 0 : legend.back().line + 1;
  const int top = py + kPad + title_h + 6 + kLine, bottom = py + kPanelH - kPad - legend_lines * kLine - kBelowAxis;
  img.text(left, top - kLine, fit(p.y_label, right - left), kInk);
  const std::string x_label = fit(p.x_label, right - left);
  img.text((left + right - text_width(x_label)) / 2, bottom + kTickText + kLine, x_label, kInk);
  draw_legend(img, px + kPad, bottom + kBelowAxis, legend);

  auto sx = [&](double v) { return to_pixel(v, xa.lo, xa.hi, left, right); };
  auto sy = [&](double v) { return to_pixel(v, ya.lo, ya.hi, bottom, top); };
  for (const auto& b : p.bands) {
    if (!std::isfinite(b.low) || !std::isfinite(b.high)) continue;
    const int y0 = pixel(sy(std::max(b.low, b.high))), y1 = pixel(sy(std::min(b.low, b.high)));
    img.fill_rect(left + 1, y0, right - left, std::max(1, y1 - y0), b.rgb);
  }
  for (size_t i = 0; i < xa.ticks.size(); ++i) {
    const int x = pixel(sx(xa.ticks[i]));
    img.line(x, top, x, bottom, kGrid);
    img.line(x, bottom, x, bottom + kTick, kAxis);
    img.text(x - text_width(x_labels[i]) / 2, bottom + kTickText, x_labels[i], kInk);
  }
  for (size_t i = 0; i < ya.ticks.size(); ++i) {
    const int y = pixel(sy(ya.ticks[i]));
    img.line(left, y, right, y, kGrid);
    img.line(left - kTick, y, left, y, kAxis);
    img.text(left - kTickText - text_width(y_labels[i]), y - kGlyphHeight / 2, y_labels[i], kInk);
  }
  for (const auto& s : p.series) {
    auto ok = [&](size_t i) { return std::isfinite(s.x[i]) && std::isfinite(s.y[i]); };
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!ok(i)) continue;
      if (i > 0 && ok(i - 1))
        img.line(sx(s.x[i - 1]), sy(s.y[i - 1]), sx(s.x[i]), sy(s.y[i]), s.rgb, 2);
      else if (i + 1 == s.x.size() || !ok(i + 1))  // an isolated point: a dot, as no line shows it
        img.fill_rect(pixel(sx(s.x[i])) - 1, pixel(sy(s.y[i])) - 1, 3, 3, s.rgb);
    }
  }
  img.line(left, top, left, bottom, kAxis);
  img.line(left, bottom, right, bottom, kAxis);
}

// One interval as a line with end caps, its mean as a square; non-finite parts are left out.
void draw_interval(Image& img, const Range& a, int x0, int x1, int y, double mean, double low, double high,
                   Rgb c) {
  auto sx = [&](double v) { return to_pixel(v, a.lo, a.hi, x0, x1); };
  if (std::isfinite(low) && std::isfinite(high)) {
    img.line(sx(low), y, sx(high), y, c, 2);
    img.line(sx(low), y - 3, sx(low), y + 3, c, 2);
    img.line(sx(high), y - 3, sx(high), y + 3, c, 2);
  }
  if (std::isfinite(mean)) img.fill_rect(pixel(sx(mean)) - 2, y - 2, 6, 6, c);
}

}  // namespace

void write_line_plots(const std::string& path, const std::vector<LinePlot>& plots, int columns) {
  if (plots.empty()) throw InvalidArgument("line plots " + path + ": no plots");
  if (plots.size() > kMaxPlots)
    throw InvalidArgument("line plots " + path + ": " + std::to_string(plots.size()) + " plots, at most " +
                          std::to_string(kMaxPlots));
  if (columns < 1) throw InvalidArgument("line plots " + path + ": columns must be >= 1, not " + std::to_string(columns));
  for (const auto& p : plots) check(p);
  const int n = static_cast<int>(plots.size()), cols = std::min(columns, n);
  Image img(cols * kPanelW, (n + cols - 1) / cols * kPanelH);
  for (int i = 0; i < n; ++i) draw_panel(img, i % cols * kPanelW, i / cols * kPanelH, plots[i]);
  img.write_png(path);
}

void write_interval_chart(const std::string& path, const std::string& title, const std::vector<IntervalRow>& rows) {
  if (rows.empty()) throw InvalidArgument("interval chart '" + title + "': no rows");
  if (rows.size() > kMaxRows)
    throw InvalidArgument("interval chart '" + title + "': " + std::to_string(rows.size()) + " rows, at most " +
                          std::to_string(kMaxRows));
  constexpr int kNameW = 24 * 6, kTrackW = 300, kRowH = 30, kHeaderH = 44;
  std::vector<std::string> gen_text, real_text;
  int numbers_w = 0;
  for (const auto& r : rows) {
    gen_text.push_back("gen  " + number(r.value) + " [" + number(r.low) + ", " + number(r.high) + "]");
    real_text.push_back("real " + number(r.real) + " [" + number(r.real_low) + ", " + number(r.real_high) + "]");
    numbers_w = std::max({numbers_w, text_width(gen_text.back()), text_width(real_text.back())});
  }
  const int track_x = kPad + kNameW + 12, numbers_x = track_x + kTrackW + 16;
  Image img(numbers_x + numbers_w + kPad, kHeaderH + static_cast<int>(rows.size()) * kRowH + kPad);
  const int title_h = draw_title(img, kPad, kPad, img.width - 2 * kPad, title);
  std::vector<LegendEntry> legend = {{"generated", kGenerated}, {"real", kReal}, {"(each row on its own scale)", kInk}};
  legend.back().swatch = false;
  for (size_t i = 1; i < legend.size(); ++i) legend[i].x = entry_end(legend[i - 1]);
  draw_legend(img, track_x, kPad + title_h + 8, legend);
  for (size_t i = 0; i < rows.size(); ++i) {
    const IntervalRow& r = rows[i];
    const int y = kHeaderH + static_cast<int>(i) * kRowH;
    Range range;
    for (double v : {r.value, r.low, r.high, r.real, r.real_low, r.real_high}) range.add(v);
    const Range a = padded(range);
    img.line(kPad, y, img.width - kPad, y, kGrid);
    img.text(kPad, y + 12, fit(r.name, kNameW), kInk);
    draw_interval(img, a, track_x, track_x + kTrackW, y + 9, r.value, r.low, r.high, kGenerated);
    draw_interval(img, a, track_x, track_x + kTrackW, y + 21, r.real, r.real_low, r.real_high, kReal);
    img.text(numbers_x, y + 6, gen_text[i], kGenerated);
    img.text(numbers_x, y + 18, real_text[i], kReal);
  }
  img.write_png(path);
}

}  // namespace motion
