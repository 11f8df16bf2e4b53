// Just enough plotting for the report, drawn with OpenCV and written as PNG
// atomically: line charts with shaded bands, grouped bar charts, and
// colour-mapped maps over the terrain with a colour bar and a scale.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace r2d::plot {

using Rgb = std::array<unsigned char, 3>;
constexpr Rgb kBlack{20, 20, 20}, kBlue{31, 119, 180}, kRed{214, 39, 40}, kGreen{44, 160, 44},
    kOrange{255, 127, 14}, kGrey{150, 150, 150}, kPurple{148, 103, 189}, kBrown{140, 86, 75},
    kPink{227, 119, 194}, kOlive{188, 189, 34}, kCyan{23, 190, 207};

struct Series {
  std::string label;
  std::vector<double> y;  // NaN: a gap
  Rgb colour = kBlack;
  int thickness = 1;
  std::vector<double> lo, hi;  // optional band (same length as y), drawn under the line
};

// Stacked panels sharing one x axis (e.g. roll and pitch over time).
struct Panel {
  std::string ylabel;
  std::vector<Series> series;
};

void line_panels(const std::string& path, const std::string& title, const std::string& xlabel,
                 const std::vector<double>& x, const std::vector<Panel>& panels, int width = 1400,
                 int panel_height = 300);

// values[g][s]: group g (e.g. an angle), series s (e.g. a method).
void grouped_bars(const std::string& path, const std::string& title, const std::string& ylabel,
                  const std::vector<std::string>& groups, const std::vector<std::string>& series,
                  const std::vector<Rgb>& colours, const std::vector<std::vector<double>>& values,
                  int width = 1000, int height = 420);

// The same with an interval on each bar (lo[g][s], hi[g][s]; empty: none)
// and dashed horizontal reference lines (e.g. 1 for a ratio, 0.68 for a
// coverage).
struct BarExtras {
  std::vector<std::vector<double>> lo, hi;
  std::vector<double> reference;
};
void grouped_bars(const std::string& path, const std::string& title, const std::string& ylabel,
                  const std::vector<std::string>& groups, const std::vector<std::string>& series,
                  const std::vector<Rgb>& colours, const std::vector<std::vector<double>>& values,
                  const BarExtras& extras, int width = 1000, int height = 420);

// A map over the terrain: value[r * cols + c] at world (x0 + c * res, y0 + r * res),
// NaN unknown (drawn grey); +y up in the image. path_xy: a polyline drawn on top.
struct MapImage {
  int rows = 0, cols = 0;
  double x0 = 0, y0 = 0, res = 0;
  std::vector<double> value;
};
void colour_map(const std::string& path, const std::string& title, const std::string& unit,
                const MapImage& m, double lo, double hi,
                const std::vector<std::array<double, 2>>& path_xy, int scale = 4);

// A map of categories (value = the category's index, NaN: none, drawn
// grey), with a legend, the driven path (black) and other paths (blue, e.g.
// a planner's; later ones darker) drawn on top.
struct Category {
  std::string label;
  Rgb colour;
};
void category_map(const std::string& path, const std::string& title, const MapImage& m,
                  const std::vector<Category>& categories,
                  const std::vector<std::array<double, 2>>& driven,
                  const std::vector<std::vector<std::array<double, 2>>>& planned, int scale = 4);

}  // namespace r2d::plot
