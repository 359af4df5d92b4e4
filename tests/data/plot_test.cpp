// The PNG raster, the report charts and the filmstrip drawn with them: files read back with
// libpng, checked for size and for colours where the data puts them.
#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iterator>
#include <limits>

#include "model/data/error.h"
#include "model/data/filmstrip.h"
#include "model/data/plot.h"
#include "model/data/png_image.h"

namespace motion {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr Rgb kRed = {200, 0, 0}, kGreen = {0, 160, 0}, kBand = {190, 210, 250}, kWhite = {255, 255, 255};

struct Png {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
  bool has(int x, int y, Rgb c) const {
    const unsigned char* p = rgb.data() + (static_cast<size_t>(y) * width + x) * 3;
    return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
  }
  // Rows (or columns) holding colour c, in order.
  std::vector<int> rows_with(Rgb c) const { return lines_with(c, true); }
  std::vector<int> columns_with(Rgb c) const { return lines_with(c, false); }
  std::vector<int> lines_with(Rgb c, bool rows) const {
    std::vector<int> found;
    for (int a = 0; a < (rows ? height : width); ++a)
      for (int b = 0; b < (rows ? width : height); ++b)
        if (rows ? has(b, a, c) : has(a, b, c)) {
          found.push_back(a);
          break;
        }
    return found;
  }
};

Png read_png(const std::string& path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) throw std::runtime_error(image.message);
  image.format = PNG_FORMAT_RGB;
  Png out{static_cast<int>(image.width), static_cast<int>(image.height),
          std::vector<unsigned char>(PNG_IMAGE_SIZE(image))};
  if (!png_image_finish_read(&image, nullptr, out.rgb.data(), 0, nullptr)) throw std::runtime_error(image.message);
  return out;
}

PlotSeries flat_series(const std::string& name, double y, Rgb c) { return {name, {0, 10}, {y, y}, c}; }

std::string invalid_argument_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "(no InvalidArgument)";
}

class Plot : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("motion-plot-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST(PngImage, TextPutsInkWhereTheGlyphIs) {
  Image img(40, 20);
  img.text(2, 3, "H", kRed);  // H: full left and right columns, a bar across the middle row
  for (int row = 0; row < kGlyphHeight; ++row) {
    EXPECT_EQ(img.get(2, 3 + row), kRed) << row;
    EXPECT_EQ(img.get(6, 3 + row), kRed) << row;
    EXPECT_EQ(img.get(4, 3 + row), row == 3 ? kRed : kWhite) << row;
    EXPECT_EQ(img.get(7, 3 + row), kWhite) << row;  // the gap after the glyph
  }
  img.text(20, 0, "!", kGreen, 2);  // '!' at scale 2: 2 x 2 blocks in its middle column
  EXPECT_EQ(img.get(24, 0), kGreen);
  EXPECT_EQ(img.get(25, 1), kGreen);
  EXPECT_EQ(img.get(24, 2 * 6), kGreen);
  EXPECT_EQ(img.get(24, 2 * 5), kWhite);  // the gap above its dot
  auto ink = [](const std::string& s) {
    Image one(kGlyphWidth, kGlyphHeight);
    one.text(0, 0, s, kRed);
    return std::count(one.rgb.begin(), one.rgb.end(), 255) < kGlyphWidth * kGlyphHeight * 3;
  };
  EXPECT_FALSE(ink(" "));
  for (char c = 33; c <= 126; ++c) EXPECT_TRUE(ink(std::string(1, c))) << c;
  Image odd(20, 10), question(20, 10);  // outside ASCII: drawn as '?'
  odd.text(0, 0, "\xC3\x01", kRed);
  question.text(0, 0, "??", kRed);
  EXPECT_EQ(odd.rgb, question.rgb);
  EXPECT_EQ(text_width("Hi"), 11);
  EXPECT_EQ(text_width("Hi", 2), 22);
  EXPECT_EQ(text_width(""), 0);
}

TEST(PngImage, LinesClipAndIgnoreNonFiniteEnds) {
  Image img(30, 10);
  img.line(-1e9, 4, 1e9, 4, kRed);  // too long to step through: clipped to the image first
  img.line(40, 5, -3, 5, kRed);     // stepped, off both ends
  for (int x = 0; x < 30; ++x) EXPECT_TRUE(img.get(x, 4) == kRed && img.get(x, 5) == kRed) << x;
  img.line(-1e300, 6, 1e300, 6, kRed);  // beyond any precision: returns, drawing what it can
  img.line(kNan, 1, 10, 1, kGreen);
  img.line(0, 2, 10, std::numeric_limits<double>::infinity(), kGreen);
  for (int x = 0; x < 30; ++x) EXPECT_TRUE(img.get(x, 1) == kWhite && img.get(x, 2) == kWhite) << x;
  img.fill_rect(-5, -5, 1000000, 2000000000, kGreen);
  EXPECT_EQ(img.get(29, 9), kGreen);
}

TEST(PngImage, RefusesEmptyAndHugeSizes) {
  EXPECT_THROW(Image(0, 10), InvalidArgument);
  EXPECT_THROW(Image(100000, 100000), InvalidArgument);
}

TEST_F(Plot, PanelsFillAGrid) {
  const LinePlot p{"p", "x", "y", {flat_series("a", 1, kRed)}, {}};
  write_line_plots(path("grid.png"), {p, p, p}, 2);
  const Png two = read_png(path("grid.png"));
  EXPECT_EQ(two.width, 2 * 480);
  EXPECT_EQ(two.height, 2 * 300);
  write_line_plots(path("row.png"), {p, p, p}, 5);  // no more columns than plots
  const Png row = read_png(path("row.png"));
  EXPECT_EQ(row.width, 3 * 480);
  EXPECT_EQ(row.height, 300);
}

// Series at y = 0 and y = 3 and a band over [1, 2]: the band fills the middle third between them.
TEST_F(Plot, BandSitsAtItsValuesUnderTheSeries) {
  write_line_plots(path("band.png"), {{"band", "t", "v", {flat_series("zero", 0, kRed), flat_series("three", 3, kGreen)},
                                       {{"real 5-95%", 1, 2, kBand}}}});
  const Png png = read_png(path("band.png"));
  const std::vector<int> zero = png.rows_with(kRed), three = png.rows_with(kGreen), band = png.rows_with(kBand);
  ASSERT_FALSE(zero.empty() || three.empty() || band.empty());
  // Legend swatches have these colours too; they sit below the axes, so take the plotted rows.
  const int y0 = zero.front(), y3 = three.front();
  const double per_unit = (y0 - y3) / 3.0;
  ASSERT_GT(per_unit, 50);
  std::vector<int> in_panel;
  std::copy_if(band.begin(), band.end(), std::back_inserter(in_panel), [&](int y) { return y < y0; });
  ASSERT_FALSE(in_panel.empty());
  EXPECT_NEAR(in_panel.front(), y0 - 2 * per_unit, 2);
  EXPECT_NEAR(in_panel.back(), y0 - per_unit, 2);
  // It spans the plot's width (bar the grid's vertical lines).
  int across = 0;
  for (int x = 0; x < png.width; ++x) across += png.has(x, static_cast<int>(y0 - 1.5 * per_unit), kBand);
  EXPECT_GT(across, 350);
}

TEST_F(Plot, NonFinitePointsLeaveAGap) {
  PlotSeries s{"", {}, {}, kRed};  // no name, so no legend swatch among the line's columns
  for (int i = 0; i <= 10; ++i) s.x.push_back(i), s.y.push_back(i == 5 ? kNan : i);
  s.x.push_back(std::numeric_limits<double>::infinity()), s.y.push_back(1);
  ASSERT_NO_THROW(write_line_plots(path("gap.png"), {{"gap", "", "", {s}, {}}}));
  const Png png = read_png(path("gap.png"));
  std::vector<int> columns = png.columns_with(kRed);
  ASSERT_GT(columns.size(), 100u);
  int widest_gap = 0;
  for (size_t i = 1; i < columns.size(); ++i) widest_gap = std::max(widest_gap, columns[i] - columns[i - 1]);
  const int line_width = columns.back() - columns.front();
  EXPECT_GT(widest_gap, line_width / 10 * 2 * 0.8) << "the 4..6 segment is missing, about 2/10 of the line";
}

TEST_F(Plot, SurvivesExtremeInput) {
  const double inf = std::numeric_limits<double>::infinity();
  LinePlot p{"extreme", "x", "y", {}, {{"inf band", -inf, inf, kBand}, {"nan band", kNan, 1, kBand}}};
  p.series.push_back({"huge", {-1e308, 0, 1e308}, {1e308, -1e308, 5}, kRed});
  p.series.push_back({"all nan", {kNan, kNan}, {kNan, 1}, kGreen});
  p.series.push_back({"one point", {1}, {1}, kGreen});
  p.series.push_back({"empty", {}, {}, kGreen});
  for (int i = 0; i < 60; ++i) p.series.push_back(flat_series("a long series name " + std::to_string(i), i, kRed));
  p.title = std::string(300, 'T');
  ASSERT_NO_THROW(write_line_plots(path("extreme.png"), {p, LinePlot{}}, 1000000));
  const Png png = read_png(path("extreme.png"));
  EXPECT_EQ(png.width, 2 * 480);
  EXPECT_FALSE(png.rows_with(kRed).empty());
}

TEST_F(Plot, RejectsBadInputNamingIt) {
  PlotSeries bad{"speed", {0, 1, 2}, {0, 1}, kRed};
  const std::string m = invalid_argument_message([&] {
    write_line_plots(path("bad.png"), {{"ok", "", "", {flat_series("a", 1, kRed)}, {}}, {"root", "", "", {bad}, {}}});
  });
  EXPECT_NE(m.find("'speed'"), std::string::npos) << m;
  EXPECT_NE(m.find("'root'"), std::string::npos) << m;
  EXPECT_FALSE(std::filesystem::exists(path("bad.png")));
  EXPECT_THROW(write_line_plots(path("none.png"), {}), InvalidArgument);
  EXPECT_THROW(write_line_plots(path("cols.png"), {LinePlot{}}, 0), InvalidArgument);
  EXPECT_THROW(write_line_plots(path("many.png"), std::vector<LinePlot>(101)), InvalidArgument);
  EXPECT_THROW(write_interval_chart(path("rows.png"), "t", {}), InvalidArgument);
}

TEST_F(Plot, IoFailureNamesThePath) {
  const std::string bad = path("no-such-dir/out.png");
  try {
    write_line_plots(bad, {LinePlot{}});
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
}

// Each row on its own scale: generated low in its range and real high, whatever the units.
TEST_F(Plot, IntervalRowsPlaceEachMeanOnItsOwnScale) {
  const std::vector<IntervalRow> rows = {{"speed", 0, 0, 1, 9, 8, 10}, {"jerk", 5000, 4000, 6000, 1000, 0, 2000},
                                         {"nan", kNan, kNan, 1, 2, 1, kNan}};
  write_interval_chart(path("intervals.png"), "Generated vs real", rows);
  const Png png = read_png(path("intervals.png"));
  EXPECT_EQ(png.height, 44 + 3 * 30 + 8);
  const Rgb generated = {40, 90, 220}, real = {220, 110, 20};
  // The leftmost pixel of a colour within a row's band of the image is its interval's low end
  // (the numbers printed in the colour are to the right of every track).
  auto leftmost = [&](int row, Rgb c) {
    for (int x = 0; x < png.width; ++x)
      for (int y = 44 + row * 30; y < 44 + (row + 1) * 30; ++y)
        if (png.has(x, y, c)) return x;
    return -1;
  };
  EXPECT_LT(leftmost(0, generated), leftmost(0, real));
  EXPECT_GT(leftmost(1, generated), leftmost(1, real));
  EXPECT_GT(leftmost(2, generated), 0);  // its numbers print even with nothing to draw
}

TEST_F(Plot, FilmstripStillWrites) {
  // Two joints: a hip and a right foot 1 m below it, walking along x for 20 frames.
  FilmstripRow row{"walk", {}, 20};
  for (int f = 0; f < 20; ++f)
    for (double v : {0.1 * f, 1.0, 0.0, 0.1 * f, 0.0, 0.0}) row.positions.push_back(v);
  write_filmstrip(path("strip.png"), {row}, {"Hips", "RightFoot"}, {-1, 0}, 5);
  const Png png = read_png(path("strip.png"));
  EXPECT_EQ(png.width, 4 * 64 + 2 * 6);
  EXPECT_EQ(png.height, 104 + 2 * 6);
  EXPECT_EQ(png.columns_with({220, 50, 40}).size(), 4u * 2);  // one 2-pixel-wide red leg a cell
}

}  // namespace
}  // namespace motion
