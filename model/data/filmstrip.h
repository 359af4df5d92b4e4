#pragma once
// A filmstrip of generated motion like the paper's figure 7: stick figures from joint positions,
// side view, every k-th frame in its own cell, a ground line, left limbs blue and right red.
#include <string>
#include <vector>

namespace motion {

struct FilmstripRow {
  std::string title;               // unused in the image; kept for the caller's legend
  std::vector<double> positions;   // frames x joints x 3, metres, y up
  int frames = 0;
};

// Writes a PNG; one or more strips (wrapped into lines of `per_line` cells) per row, rows
// stacked. Throws InvalidArgument on inconsistent input, std::runtime_error on I/O failure.
void write_filmstrip(const std::string& path, const std::vector<FilmstripRow>& rows,
                     const std::vector<std::string>& joint_names, const std::vector<int>& parents,
                     int every, int per_line = 15);

}  // namespace motion
