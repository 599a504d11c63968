// Inline SVG for the report: line charts (training curves) and a colour bar.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace atlasgs {

struct ChartSeries {
  std::string name;
  std::vector<double> x, y;  // same length; non-finite (and, on a log axis, non-positive) y are skipped
};

struct ChartOptions {
  std::string title, x_label, y_label;
  int width = 560, height = 300;
  bool log_y = false;
};

std::string LineChartSvg(const std::vector<ChartSeries>& series, const ChartOptions& options);

// Horizontal colour bar from 0 to max_value with ticks, labelled with `unit` (e.g. "cm").
std::string ColorBarSvg(const std::function<Eigen::Vector3f(double)>& colormap, double max_value,
                        const std::string& unit, int width = 360);

// "Nice" tick values covering [lo, hi] (about `count` of them, steps 1, 2 or 5 x 10^k).
std::vector<double> NiceTicks(double lo, double hi, int count = 5);

// Escapes &, <, >, " for HTML/SVG text.
std::string HtmlEscape(const std::string& text);

}  // namespace atlasgs
