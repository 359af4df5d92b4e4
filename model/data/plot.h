#pragma once
// PNG charts for the evaluation reports, drawn without any plotting library: line plots in a grid
// of panels, and a chart of generated against real means with their intervals.
#include <array>
#include <string>
#include <vector>

namespace motion {

struct PlotSeries {
  std::string name;  // in the legend; empty leaves it out
  std::vector<double> x, y;
  std::array<unsigned char, 3> rgb;
};

// A horizontal band (e.g. the real 5-95% range) drawn under the series.
struct PlotBand {
  std::string name;
  double low = 0, high = 0;
  std::array<unsigned char, 3> rgb;
};

struct LinePlot {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  std::vector<PlotBand> bands;
};

// Panels in a grid of `columns`, each with axes, 4-6 ticks with numeric labels (nice round steps),
// title, axis labels and a legend. Non-finite points are skipped (a gap in the line). Axis ranges
// cover every series and band with a small margin; a flat range gets a default span.
// Throws InvalidArgument naming the plot and series on mismatched x/y sizes, on no plots (or more
// than 100) and on columns < 1; std::runtime_error naming the path on I/O failure.
void write_line_plots(const std::string& path, const std::vector<LinePlot>& plots, int columns = 2);

// One row per metric: the generated mean with its interval and the real mean with its interval,
// side by side, each row scaled to its own range (values differ in units), with the row's name and
// numbers printed. Throws InvalidArgument on no rows (or more than 1000), std::runtime_error on I/O.
struct IntervalRow {
  std::string name;
  double value = 0, low = 0, high = 0, real = 0, real_low = 0, real_high = 0;
};
void write_interval_chart(const std::string& path, const std::string& title,
                          const std::vector<IntervalRow>& rows);

}  // namespace motion
