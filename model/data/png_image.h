#pragma once
// A white RGB raster with the few primitives the filmstrip and the report charts draw (lines,
// rectangles, 5x7 bitmap text) and a libpng writer. Drawing clips to the image, so callers may
// pass any coordinates.
#include <array>
#include <string>
#include <vector>

namespace motion {

using Rgb = std::array<unsigned char, 3>;

constexpr int kGlyphWidth = 5, kGlyphHeight = 7;  // pixels at scale 1; glyphs advance by 6

// Pixels across `text` at `scale`, without the gap after its last glyph.
int text_width(const std::string& text, int scale = 1);

struct Image {
  int width, height;
  std::vector<unsigned char> rgb;  // row-major, 3 bytes a pixel

  // Throws InvalidArgument for a size below 1x1 or above the 64M-pixel cap.
  Image(int width, int height);

  void set(int x, int y, Rgb c);
  Rgb get(int x, int y) const;  // the pixel, which must be inside
  // Steps along the longer axis, rounding each step to a pixel and drawing a square of side
  // `thickness` there (down and right of it). Non-finite ends draw nothing.
  void line(double x0, double y0, double x1, double y1, Rgb c, int thickness = 1);
  void fill_rect(int x, int y, int w, int h, Rgb c);
  // (x, y) is the top left of the first glyph; characters outside ASCII 32..126 draw as '?'.
  void text(int x, int y, const std::string& s, Rgb c, int scale = 1);
  // Throws std::runtime_error naming `path` if it cannot be written.
  void write_png(const std::string& path) const;
};

}  // namespace motion
