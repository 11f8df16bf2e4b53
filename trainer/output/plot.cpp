#include "output/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/file_output.hpp"

namespace r2d::plot {

namespace {

const cv::Scalar kInk(40, 40, 40), kGridLine(225, 225, 225), kWhite(255, 255, 255);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Scalar bgr(const Rgb& c) { return cv::Scalar(c[2], c[1], c[0]); }

void save(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) throw std::runtime_error(path + ": PNG encoding failed");
  write_file_atomically(path, std::string(png.begin(), png.end()), true);
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double size = 0.45, int thick = 1,
          cv::Scalar colour = kInk) {
  cv::putText(img, s, at, kFont, size, colour, thick, cv::LINE_AA);
}

// Ticks at 1, 2 or 5 times a power of ten, about n of them over [lo, hi].
std::vector<double> ticks(double lo, double hi, int n) {
  const double raw = (hi - lo) / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  double step = p;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * p;
    if (step >= raw) break;
  }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) t.push_back(v);
  return t;
}

std::string fmt(double v) {
  if (std::fabs(v) < 1e-12) v = 0;  // no "-0" from tick arithmetic
  char b[32];
  std::snprintf(b, sizeof b, std::fabs(v) >= 100 || v == std::round(v) ? "%.0f" : "%.2g", v);
  return b;
}

struct Frame {
  cv::Rect area;
  double x0, x1, y0, y1;
  cv::Point at(double x, double y) const {
    return cv::Point(
        area.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * area.width)),
        area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height)));
  }
};

void axes(cv::Mat& img, const Frame& f, const std::string& ylabel, bool xticks) {
  for (double v : ticks(f.y0, f.y1, 5)) {
    const cv::Point p = f.at(f.x0, v);
    cv::line(img, p, cv::Point(f.area.x + f.area.width, p.y), kGridLine, 1);
    text(img, fmt(v), cv::Point(f.area.x - 45, p.y + 4), 0.4);
  }
  if (xticks) {
    for (double v : ticks(f.x0, f.x1, 10)) {
      const cv::Point p = f.at(v, f.y0);
      cv::line(img, p, cv::Point(p.x, p.y + 5), kInk, 1);
      text(img, fmt(v), cv::Point(p.x - 10, p.y + 20), 0.4);
    }
  }
  cv::rectangle(img, f.area, kInk, 1);
  text(img, ylabel, cv::Point(f.area.x + 6, f.area.y + 16), 0.45);
}

}  // namespace

void line_panels(const std::string& path, const std::string& title, const std::string& xlabel,
                 const std::vector<double>& x, const std::vector<Panel>& panels, int width,
                 int panel_height) {
  if (x.empty() || panels.empty()) throw std::runtime_error(path + ": nothing to plot");
  const int left = 70, right = 20, top = 50, gap = 30, bottom = 60;
  const int h = top + static_cast<int>(panels.size()) * (panel_height + gap) + bottom;
  cv::Mat img(h, width, CV_8UC3, kWhite);
  text(img, title, cv::Point(left, 30), 0.6, 1);
  const auto [xmin, xmax] = std::minmax_element(x.begin(), x.end());
  for (size_t p = 0; p < panels.size(); ++p) {
    double lo = INFINITY, hi = -INFINITY;
    for (const Series& s : panels[p].series) {
      for (size_t i = 0; i < s.y.size(); ++i) {
        for (double v :
             {s.y[i], s.lo.empty() ? s.y[i] : s.lo[i], s.hi.empty() ? s.y[i] : s.hi[i]}) {
          if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
        }
      }
    }
    if (!std::isfinite(lo)) lo = -1, hi = 1;
    const double pad = 0.05 * std::max(hi - lo, 1e-6);
    const Frame f{cv::Rect(left, top + static_cast<int>(p) * (panel_height + gap),
                           width - left - right, panel_height),
                  *xmin, std::max(*xmax, *xmin + 1e-9), lo - pad, hi + pad};
    // Bands first, lightened, then the lines over them.
    for (const Series& s : panels[p].series) {
      if (s.lo.empty()) continue;
      cv::Mat layer = img.clone();
      for (size_t i = 1; i < x.size(); ++i) {
        if (!std::isfinite(s.lo[i - 1]) || !std::isfinite(s.lo[i])) continue;
        const cv::Point q[4] = {f.at(x[i - 1], s.lo[i - 1]), f.at(x[i], s.lo[i]),
                                f.at(x[i], s.hi[i]), f.at(x[i - 1], s.hi[i - 1])};
        cv::fillConvexPoly(layer, q, 4, bgr(s.colour), cv::LINE_AA);
      }
      cv::addWeighted(layer, 0.25, img, 0.75, 0, img);
    }
    for (const Series& s : panels[p].series) {
      for (size_t i = 1; i < x.size() && i < s.y.size(); ++i) {
        if (!std::isfinite(s.y[i - 1]) || !std::isfinite(s.y[i])) continue;
        cv::line(img, f.at(x[i - 1], s.y[i - 1]), f.at(x[i], s.y[i]), bgr(s.colour), s.thickness,
                 cv::LINE_AA);
      }
    }
    axes(img, f, panels[p].ylabel, p + 1 == panels.size());
    // Legend, top right of each panel.
    int ly = f.area.y + 18;
    for (const Series& s : panels[p].series) {
      const int lx = f.area.x + f.area.width - 260;
      cv::line(img, cv::Point(lx, ly - 4), cv::Point(lx + 25, ly - 4), bgr(s.colour), 2,
               cv::LINE_AA);
      text(img, s.label, cv::Point(lx + 32, ly), 0.4);
      ly += 18;
    }
  }
  text(img, xlabel, cv::Point(width / 2 - 40, h - 15), 0.45);
  save(path, img);
}

void grouped_bars(const std::string& path, const std::string& title, const std::string& ylabel,
                  const std::vector<std::string>& groups, const std::vector<std::string>& series,
                  const std::vector<Rgb>& colours, const std::vector<std::vector<double>>& values,
                  int width, int height) {
  grouped_bars(path, title, ylabel, groups, series, colours, values, BarExtras{}, width, height);
}

void grouped_bars(const std::string& path, const std::string& title, const std::string& ylabel,
                  const std::vector<std::string>& groups, const std::vector<std::string>& series,
                  const std::vector<Rgb>& colours, const std::vector<std::vector<double>>& values,
                  const BarExtras& ex, int width, int height) {
  const int left = 70, right = 20, top = 60, bottom = 50;
  cv::Mat img(height, width, CV_8UC3, kWhite);
  text(img, title, cv::Point(left, 28), 0.6, 1);
  const bool whiskers = !ex.hi.empty();
  double hi = 0;
  for (size_t g = 0; g < values.size(); ++g) {
    for (size_t s = 0; s < values[g].size(); ++s) {
      const double v = whiskers && std::isfinite(ex.hi[g][s]) ? ex.hi[g][s] : values[g][s];
      if (std::isfinite(v)) hi = std::max(hi, v);
    }
  }
  for (double r : ex.reference) hi = std::max(hi, r);
  const Frame f{cv::Rect(left, top, width - left - right, height - top - bottom), 0, 1, 0,
                hi > 0 ? hi * 1.15 : 1};
  axes(img, f, ylabel, false);
  const double gw = 1.0 / static_cast<double>(groups.size());
  const double bw = 0.8 * gw / static_cast<double>(series.size());
  for (size_t g = 0; g < groups.size(); ++g) {
    const double gx = static_cast<double>(g) * gw;
    for (size_t s = 0; s < series.size(); ++s) {
      const double v = values[g][s];
      if (!std::isfinite(v)) continue;
      const double x = gx + 0.1 * gw + static_cast<double>(s) * bw;
      cv::rectangle(img, cv::Rect(f.at(x, v), f.at(x + bw * 0.9, 0)), bgr(colours[s]), cv::FILLED);
      if (whiskers && std::isfinite(ex.lo[g][s]) && std::isfinite(ex.hi[g][s])) {
        const double xc = x + 0.45 * bw;
        cv::line(img, f.at(xc, ex.lo[g][s]), f.at(xc, ex.hi[g][s]), kInk, 1, cv::LINE_AA);
        for (double y : {ex.lo[g][s], ex.hi[g][s]})
          cv::line(img, f.at(x + 0.25 * bw, y), f.at(x + 0.65 * bw, y), kInk, 1, cv::LINE_AA);
      } else {
        text(img, fmt(v), f.at(x, v) + cv::Point(0, -4), 0.35);
      }
    }
    text(img, groups[g], f.at(gx + 0.1 * gw, 0) + cv::Point(0, 20), 0.42);
  }
  for (double r : ex.reference) {
    for (double x = 0; x < 1; x += 0.01)
      cv::line(img, f.at(x, r), f.at(std::min(1.0, x + 0.005), r), kInk, 1, cv::LINE_AA);
  }
  int lx = left + 10;
  for (size_t s = 0; s < series.size(); ++s) {
    cv::rectangle(img, cv::Rect(lx, 40, 14, 10), bgr(colours[s]), cv::FILLED);
    text(img, series[s], cv::Point(lx + 20, 50), 0.4);
    lx += 30 + 9 * static_cast<int>(series[s].size());
  }
  save(path, img);
}

void colour_map(const std::string& path, const std::string& title, const std::string& unit,
                const MapImage& m, double lo, double hi,
                const std::vector<std::array<double, 2>>& path_xy, int scale) {
  if (m.rows <= 0 || m.cols <= 0) throw std::runtime_error(path + ": empty map");
  const int top = 40, side = 110;
  cv::Mat grey(m.rows * scale, m.cols * scale, CV_8UC1, cv::Scalar(0));
  cv::Mat known(grey.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      const double v = m.value[static_cast<size_t>(r) * m.cols + c];
      if (!std::isfinite(v)) continue;
      const cv::Rect cell(c * scale, (m.rows - 1 - r) * scale, scale, scale);
      grey(cell).setTo(
          static_cast<int>(std::lround(255 * std::clamp((v - lo) / (hi - lo), 0.0, 1.0))));
      known(cell).setTo(255);
    }
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(200, 200, 200), known == 0);
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround((x - m.x0) / m.res * scale)) + scale / 2,
                     (m.rows - 1) * scale -
                         static_cast<int>(std::lround((y - m.y0) / m.res * scale)) + scale / 2);
  };
  for (size_t i = 1; i < path_xy.size(); ++i)
    cv::line(colour, px(path_xy[i - 1][0], path_xy[i - 1][1]), px(path_xy[i][0], path_xy[i][1]),
             cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  cv::Mat img(colour.rows + top + 40, colour.cols + side, CV_8UC3, kWhite);
  colour.copyTo(img(cv::Rect(0, top, colour.cols, colour.rows)));
  text(img, title, cv::Point(5, 25), 0.55);
  // Colour bar with five labels.
  const int bh = std::min(colour.rows, 300), bx = colour.cols + 15, by = top;
  cv::Mat ramp(bh, 1, CV_8UC1);
  for (int i = 0; i < bh; ++i)
    ramp.at<uint8_t>(i) = static_cast<uint8_t>(255 - 255 * i / std::max(bh - 1, 1));
  cv::Mat ramp_c;
  cv::applyColorMap(ramp, ramp_c, cv::COLORMAP_TURBO);
  cv::resize(ramp_c, ramp_c, cv::Size(18, bh), 0, 0, cv::INTER_NEAREST);
  ramp_c.copyTo(img(cv::Rect(bx, by, 18, bh)));
  for (int k = 0; k <= 4; ++k) {
    text(img, fmt(hi - (hi - lo) * k / 4.0), cv::Point(bx + 24, by + 5 + (bh - 1) * k / 4), 0.4);
  }
  text(img, unit, cv::Point(bx, by + bh + 20), 0.4);
  // 1 m scale.
  const int pm = static_cast<int>(std::lround(scale / m.res));
  const int sy = top + colour.rows + 25;
  cv::line(img, cv::Point(10, sy), cv::Point(10 + pm, sy), kInk, 2);
  text(img, "1 m; grey: unknown; white: the rover's path", cv::Point(20 + pm, sy + 5), 0.4);
  save(path, img);
}

void category_map(const std::string& path, const std::string& title, const MapImage& m,
                  const std::vector<Category>& categories,
                  const std::vector<std::array<double, 2>>& driven,
                  const std::vector<std::vector<std::array<double, 2>>>& planned, int scale) {
  if (m.rows <= 0 || m.cols <= 0) throw std::runtime_error(path + ": empty map");
  const int top = 40, side = 190;
  cv::Mat map(m.rows * scale, m.cols * scale, CV_8UC3, cv::Scalar(200, 200, 200));
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      const double v = m.value[static_cast<size_t>(r) * m.cols + c];
      if (!std::isfinite(v) || v < 0 || v >= static_cast<double>(categories.size())) continue;
      map(cv::Rect(c * scale, (m.rows - 1 - r) * scale, scale, scale))
          .setTo(bgr(categories[static_cast<size_t>(v)].colour));
    }
  }
  auto px = [&](const std::array<double, 2>& p) {
    return cv::Point(static_cast<int>(std::lround((p[0] - m.x0) / m.res * scale)) + scale / 2,
                     (m.rows - 1) * scale -
                         static_cast<int>(std::lround((p[1] - m.y0) / m.res * scale)) + scale / 2);
  };
  auto polyline = [&](const std::vector<std::array<double, 2>>& line, cv::Scalar colour, int w) {
    for (size_t i = 1; i < line.size(); ++i)
      cv::line(map, px(line[i - 1]), px(line[i]), colour, w, cv::LINE_AA);
  };
  polyline(driven, kInk, 2);
  for (size_t k = 0; k < planned.size(); ++k) {
    // From light to dark blue in the order the paths were planned.
    const double f =
        planned.size() > 1 ? static_cast<double>(k) / static_cast<double>(planned.size() - 1) : 1.0;
    polyline(planned[k], cv::Scalar(255, 200 - 150 * f, 120 - 100 * f), 1);
  }
  cv::Mat img(map.rows + top + 40, map.cols + side, CV_8UC3, kWhite);
  map.copyTo(img(cv::Rect(0, top, map.cols, map.rows)));
  text(img, title, cv::Point(5, 25), 0.55);
  const int lx = map.cols + 15;
  int ly = top + 10;
  for (const Category& c : categories) {
    cv::rectangle(img, cv::Rect(lx, ly - 10, 14, 14), bgr(c.colour), cv::FILLED);
    text(img, c.label, cv::Point(lx + 20, ly + 2), 0.4);
    ly += 22;
  }
  cv::rectangle(img, cv::Rect(lx, ly - 10, 14, 14), cv::Scalar(200, 200, 200), cv::FILLED);
  text(img, "no node", cv::Point(lx + 20, ly + 2), 0.4);
  ly += 22;
  cv::line(img, cv::Point(lx, ly - 3), cv::Point(lx + 14, ly - 3), kInk, 2);
  text(img, "driven", cv::Point(lx + 20, ly + 2), 0.4);
  ly += 22;
  cv::line(img, cv::Point(lx, ly - 3), cv::Point(lx + 14, ly - 3), cv::Scalar(255, 50, 20), 1);
  text(img, "planned (" + std::to_string(planned.size()) + ")", cv::Point(lx + 20, ly + 2), 0.4);
  const int pm = static_cast<int>(std::lround(scale / m.res));
  const int sy = top + map.rows + 25;
  cv::line(img, cv::Point(10, sy), cv::Point(10 + pm, sy), kInk, 2);
  text(img, "1 m", cv::Point(20 + pm, sy + 5), 0.4);
  save(path, img);
}

}  // namespace r2d::plot
