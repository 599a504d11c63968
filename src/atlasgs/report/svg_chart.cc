#include "atlasgs/report/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace atlasgs {
namespace {

const char* const kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

std::string TickLabel(double v) {
  char buf[32];
  const double a = std::abs(v);
  if (a != 0 && (a < 1e-3 || a >= 1e5)) std::snprintf(buf, sizeof(buf), "%.0e", v);
  else std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

std::string Hex(const Eigen::Vector3f& c) {
  char buf[8];
  auto b = [](float x) { return int(std::lround(std::clamp(x, 0.0f, 1.0f) * 255)); };
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", b(c[0]), b(c[1]), b(c[2]));
  return buf;
}

}  // namespace

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int count) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, count);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> ticks;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    ticks.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return ticks;
}

std::string LineChartSvg(const std::vector<ChartSeries>& series, const ChartOptions& o) {
  const double left = 62, right = 130, top = 28, bottom = 44;
  const double pw = o.width - left - right, ph = o.height - top - bottom;
  auto usable = [&](double y) { return std::isfinite(y) && (!o.log_y || y > 0); };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!usable(s.y[i]) || !std::isfinite(s.x[i])) continue;
      const double y = o.log_y ? std::log10(s.y[i]) : s.y[i];
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << o.width << "\" height=\"" << o.height
      << "\" viewBox=\"0 0 " << o.width << " " << o.height << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  svg << "<text x=\"" << Num(left + pw / 2) << "\" y=\"16\" text-anchor=\"middle\" font-size=\"13\">"
      << HtmlEscape(o.title) << "</text>\n";
  if (!std::isfinite(x0)) {
    svg << "<text x=\"" << Num(left + pw / 2) << "\" y=\"" << Num(top + ph / 2) << "\" text-anchor=\"middle\">no data</text>\n</svg>\n";
    return svg.str();
  }
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) {
    const double pad = o.log_y ? 0.5 : std::max(1e-6, std::abs(y0) * 0.05);
    y0 -= pad, y1 += pad;
  }
  if (o.log_y) y0 = std::floor(y0), y1 = std::ceil(y1);
  auto px = [&](double x) { return left + (x - x0) / (x1 - x0) * pw; };
  auto py = [&](double y) { return top + (1 - (y - y0) / (y1 - y0)) * ph; };
  svg << "<rect x=\"" << Num(left) << "\" y=\"" << Num(top) << "\" width=\"" << Num(pw) << "\" height=\"" << Num(ph)
      << "\" fill=\"none\" stroke=\"#888\"/>\n";
  for (double t : NiceTicks(x0, x1, 6)) {
    svg << "<line x1=\"" << Num(px(t)) << "\" y1=\"" << Num(top + ph) << "\" x2=\"" << Num(px(t)) << "\" y2=\""
        << Num(top + ph + 4) << "\" stroke=\"#888\"/><text x=\"" << Num(px(t)) << "\" y=\"" << Num(top + ph + 16)
        << "\" text-anchor=\"middle\">" << TickLabel(t) << "</text>\n";
  }
  std::vector<double> yticks;
  if (o.log_y) {
    for (double e = y0; e <= y1 + 1e-9; e += 1) yticks.push_back(e);
  } else {
    yticks = NiceTicks(y0, y1, 5);
  }
  for (double t : yticks) {
    svg << "<line x1=\"" << Num(left) << "\" y1=\"" << Num(py(t)) << "\" x2=\"" << Num(left + pw) << "\" y2=\""
        << Num(py(t)) << "\" stroke=\"#eee\"/><text x=\"" << Num(left - 6) << "\" y=\"" << Num(py(t) + 4)
        << "\" text-anchor=\"end\">" << TickLabel(o.log_y ? std::pow(10.0, t) : t) << "</text>\n";
  }
  svg << "<text x=\"" << Num(left + pw / 2) << "\" y=\"" << o.height - 6 << "\" text-anchor=\"middle\">"
      << HtmlEscape(o.x_label) << "</text>\n";
  svg << "<text transform=\"translate(14 " << Num(top + ph / 2) << ") rotate(-90)\" text-anchor=\"middle\">"
      << HtmlEscape(o.y_label) << (o.log_y ? " (log)" : "") << "</text>\n";
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const char* color = kPalette[k % (sizeof(kPalette) / sizeof(kPalette[0]))];
    std::ostringstream pts;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!usable(s.y[i]) || !std::isfinite(s.x[i])) continue;
      pts << Num(px(s.x[i])) << "," << Num(py(o.log_y ? std::log10(s.y[i]) : s.y[i])) << " ";
    }
    svg << "<polyline fill=\"none\" stroke=\"" << color << "\" stroke-width=\"1.5\" points=\"" << pts.str() << "\"/>\n";
    const double ly = top + 10 + 16 * k;
    svg << "<line x1=\"" << Num(left + pw + 10) << "\" y1=\"" << Num(ly) << "\" x2=\"" << Num(left + pw + 28)
        << "\" y2=\"" << Num(ly) << "\" stroke=\"" << color << "\" stroke-width=\"2\"/><text x=\""
        << Num(left + pw + 32) << "\" y=\"" << Num(ly + 4) << "\">" << HtmlEscape(s.name) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

std::string ColorBarSvg(const std::function<Eigen::Vector3f(double)>& colormap, double max_value,
                        const std::string& unit, int width) {
  const int bar_h = 14, left = 10, right = 40;
  const double bw = width - left - right;
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"40\" font-family=\"sans-serif\" "
      << "font-size=\"11\">\n<defs><linearGradient id=\"cbar\">";
  for (int i = 0; i <= 10; ++i)
    svg << "<stop offset=\"" << i * 10 << "%\" stop-color=\"" << Hex(colormap(i / 10.0)) << "\"/>";
  svg << "</linearGradient></defs>\n<rect x=\"" << left << "\" y=\"4\" width=\"" << Num(bw) << "\" height=\"" << bar_h
      << "\" fill=\"url(#cbar)\" stroke=\"#888\"/>\n";
  for (double t : NiceTicks(0, max_value, 5)) {
    const double x = left + t / max_value * bw;
    svg << "<line x1=\"" << Num(x) << "\" y1=\"" << 4 + bar_h << "\" x2=\"" << Num(x) << "\" y2=\"" << 8 + bar_h
        << "\" stroke=\"#444\"/><text x=\"" << Num(x) << "\" y=\"" << 20 + bar_h << "\" text-anchor=\"middle\">"
        << TickLabel(t) << "</text>\n";
  }
  svg << "<text x=\"" << Num(left + bw + 6) << "\" y=\"" << 4 + bar_h - 2 << "\">" << HtmlEscape(unit) << "</text>\n</svg>\n";
  return svg.str();
}

}  // namespace atlasgs
