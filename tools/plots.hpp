// SVG plots written by the project itself (no plotting program): line charts (training curves),
// grouped bar charts (success / collision per scene) and histograms (step times). Used by the
// trainer (curve.svg), fabrics-eval --record and fabrics-plot.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

namespace plots {

/// One line of a line chart.
struct Series {
  std::string name;            ///< Legend entry.
  std::string colour;          ///< SVG colour.
  std::vector<double> x, y;    ///< Points (NaN y: skipped).
  double width = 1.5;          ///< Stroke width (px).
  bool markers = false;        ///< Circles at the points.
};

/// Axis options.
struct Axes {
  std::string title, xlabel, ylabel;
  bool percent = false;  ///< y in [0, 1] shown as 0–100 %.
};

namespace internal {
inline std::string f(double x) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}
inline std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}
// A "nice" tick step for the range [0, hi] with about n ticks.
inline double tick_step(double hi, int n) {
  const double raw = hi / n, mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}
inline std::string label(double v, bool percent) {
  if (percent) return f(std::round(100 * v)) + "%";
  char b[48];
  const double a = std::abs(v);
  if (a >= 1e6) std::snprintf(b, sizeof b, "%.3gM", v / 1e6);
  else if (a >= 1e4) std::snprintf(b, sizeof b, "%.3gk", v / 1e3);
  else std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// Frame of a W × H chart with margins; maps data to pixels.
struct Frame {
  double W = 640, H = 380, L = 64, R = 20, T = 52, B = 50;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  double px(double x) const { return L + (W - L - R) * (x - x0) / (x1 - x0); }
  double py(double y) const { return H - B - (H - T - B) * (y - y0) / (y1 - y0); }
};

inline std::string open(const Frame& fr, const Axes& ax) {
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + f(fr.W) + "\" height=\"" + f(fr.H) +
                  "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + f(fr.L) + "\" y=\"20\" font-size=\"13\">" + esc(ax.title) + "</text>\n";
  s += "<text x=\"" + f((fr.L + fr.W - fr.R) / 2) + "\" y=\"" + f(fr.H - 10) + "\" text-anchor=\"middle\">" + esc(ax.xlabel) + "</text>\n";
  s += "<text transform=\"translate(14," + f((fr.T + fr.H - fr.B) / 2) + ") rotate(-90)\" text-anchor=\"middle\">" + esc(ax.ylabel) + "</text>\n";
  return s;
}
inline std::string y_grid(const Frame& fr, bool percent) {
  std::string s;
  const double step = percent ? 0.25 : tick_step(fr.y1 - fr.y0, 4);
  for (double v = fr.y0; v <= fr.y1 + 1e-9 * std::abs(fr.y1); v += step)
    s += "<line x1=\"" + f(fr.L) + "\" x2=\"" + f(fr.W - fr.R) + "\" y1=\"" + f(fr.py(v)) + "\" y2=\"" + f(fr.py(v)) +
         "\" stroke=\"#ddd\"/><text x=\"" + f(fr.L - 6) + "\" y=\"" + f(fr.py(v) + 4) + "\" text-anchor=\"end\">" + label(v, percent) + "</text>\n";
  return s;
}
inline std::string axes_lines(const Frame& fr) {
  return "<line x1=\"" + f(fr.L) + "\" x2=\"" + f(fr.L) + "\" y1=\"" + f(fr.T) + "\" y2=\"" + f(fr.H - fr.B) + "\" stroke=\"black\"/>\n" +
         "<line x1=\"" + f(fr.L) + "\" x2=\"" + f(fr.W - fr.R) + "\" y1=\"" + f(fr.H - fr.B) + "\" y2=\"" + f(fr.H - fr.B) + "\" stroke=\"black\"/>\n";
}
inline std::string legend(const Frame& fr, const std::vector<std::pair<std::string, std::string>>& entries) {
  std::string s;
  double x = fr.W - fr.R;
  for (auto it = entries.rbegin(); it != entries.rend(); ++it) {
    x -= 14 + 7.0 * static_cast<double>(it->first.size()) + 12;
    s += "<rect x=\"" + f(x) + "\" y=\"" + f(fr.T - 26) + "\" width=\"10\" height=\"10\" fill=\"" + it->second + "\"/><text x=\"" +
         f(x + 14) + "\" y=\"" + f(fr.T - 17) + "\">" + esc(it->first) + "</text>\n";
  }
  return s;
}
}  // namespace internal

/// A line chart of \p series (x from 0; y from 0, or 0–100 % with Axes::percent).
inline std::string line_chart(const Axes& ax, const std::vector<Series>& series) {
  internal::Frame fr;
  fr.x1 = 1e-12, fr.y1 = ax.percent ? 1.0 : 1e-12;
  double ymin = 0;
  for (const Series& s : series)
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      fr.x1 = std::max(fr.x1, s.x[i]);
      if (!ax.percent) fr.y1 = std::max(fr.y1, s.y[i]), ymin = std::min(ymin, s.y[i]);
    }
  if (!ax.percent) {
    const double step = internal::tick_step(fr.y1 - ymin, 4);
    fr.y0 = std::floor(ymin / step) * step, fr.y1 = std::ceil(fr.y1 / step) * step;
  }
  std::string svg = internal::open(fr, ax) + internal::y_grid(fr, ax.percent);
  const double xs = internal::tick_step(fr.x1, 5);
  for (double v = 0; v <= fr.x1 * (1 + 1e-9); v += xs)
    svg += "<text x=\"" + internal::f(fr.px(v)) + "\" y=\"" + internal::f(fr.H - fr.B + 18) + "\" text-anchor=\"middle\">" + internal::label(v, false) + "</text>\n";
  std::vector<std::pair<std::string, std::string>> entries;
  for (const Series& s : series) {
    std::string pts;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) pts += internal::f(fr.px(s.x[i])) + "," + internal::f(fr.py(s.y[i])) + " ";
    if (pts.empty()) continue;
    svg += "<polyline fill=\"none\" stroke=\"" + s.colour + "\" stroke-width=\"" + internal::f(s.width) + "\" points=\"" + pts + "\"/>\n";
    if (s.markers)
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          svg += "<circle cx=\"" + internal::f(fr.px(s.x[i])) + "\" cy=\"" + internal::f(fr.py(s.y[i])) + "\" r=\"3\" fill=\"" + s.colour + "\"/>\n";
    entries.emplace_back(s.name, s.colour);
  }
  return svg + internal::axes_lines(fr) + internal::legend(fr, entries) + "</svg>\n";
}

/// Grouped bars: one group per category, one bar per series (values[series][category]); y in % with
/// Axes::percent. Values are written above the bars.
inline std::string bar_chart(const Axes& ax, const std::vector<std::string>& categories,
                             const std::vector<std::pair<std::string, std::string>>& series,  // name, colour
                             const std::vector<std::vector<double>>& values) {
  internal::Frame fr;
  fr.W = std::max(640.0, 110.0 * static_cast<double>(categories.size()) + 90);
  std::size_t longest = 0;
  for (const std::string& c : categories) longest = std::max(longest, c.size());
  const bool slanted = 7.0 * static_cast<double>(longest) > 100.0;  // labels wider than a group: slant them
  fr.B = slanted ? 40 + 5.0 * static_cast<double>(longest) : 60;
  fr.H += fr.B - 50;
  if (slanted) fr.L = std::max(fr.L, 5.5 * static_cast<double>(longest));
  if (!ax.percent) {
    double hi = 1e-12;
    for (const auto& v : values)
      for (double x : v)
        if (std::isfinite(x)) hi = std::max(hi, x);
    const double step = internal::tick_step(hi, 4);
    fr.y1 = std::ceil(hi / step) * step;
  }
  std::string svg = internal::open(fr, ax) + internal::y_grid(fr, ax.percent);
  const double group = (fr.W - fr.L - fr.R) / std::max<std::size_t>(1, categories.size());
  const double bar = 0.8 * group / std::max<std::size_t>(1, series.size());
  for (std::size_t c = 0; c < categories.size(); ++c) {
    const double g0 = fr.L + group * static_cast<double>(c) + 0.1 * group;
    for (std::size_t s = 0; s < series.size(); ++s) {
      const double v = c < values[s].size() ? values[s][c] : NAN;
      if (!std::isfinite(v)) continue;
      const double x = g0 + bar * static_cast<double>(s), y = fr.py(v);
      svg += "<rect x=\"" + internal::f(x) + "\" y=\"" + internal::f(y) + "\" width=\"" + internal::f(bar - 2) + "\" height=\"" +
             internal::f(fr.py(fr.y0) - y) + "\" fill=\"" + series[s].second + "\"/>\n";
      svg += "<text x=\"" + internal::f(x + bar / 2 - 1) + "\" y=\"" + internal::f(y - 3) + "\" text-anchor=\"middle\" font-size=\"10\">" +
             internal::label(v, ax.percent) + "</text>\n";
    }
    const double lx = g0 + 0.4 * group, ly = fr.H - fr.B + 16;
    svg += "<text x=\"" + internal::f(lx) + "\" y=\"" + internal::f(ly) + "\" text-anchor=\"" + (slanted ? "end" : "middle") + "\"" +
           (slanted ? " transform=\"rotate(-30 " + internal::f(lx) + " " + internal::f(ly) + ")\"" : "") + ">" + internal::esc(categories[c]) + "</text>\n";
  }
  return svg + internal::axes_lines(fr) + internal::legend(fr, series) + "</svg>\n";
}

/// Histogram of \p values (e.g. step times in µs) in \p bins equal bins from the minimum to the
/// 99th percentile (values beyond go in the last bin); the median is marked.
inline std::string histogram(const Axes& ax, std::vector<double> values, int bins = 40) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  internal::Frame fr;
  std::string svg;
  if (values.empty()) {
    svg = internal::open(fr, ax) + internal::axes_lines(fr);
    return svg + "<text x=\"" + internal::f(fr.W / 2) + "\" y=\"" + internal::f(fr.H / 2) + "\" text-anchor=\"middle\">no data</text></svg>\n";
  }
  std::sort(values.begin(), values.end());
  const double lo = values.front(), median = values[values.size() / 2];
  double hi = values[std::min(values.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(values.size())))];
  if (!(hi > lo)) hi = lo + 1;
  std::vector<double> count(static_cast<std::size_t>(bins), 0.0);
  for (double v : values) count[static_cast<std::size_t>(std::clamp(static_cast<int>((v - lo) / (hi - lo) * bins), 0, bins - 1))] += 1;
  fr.x0 = lo, fr.x1 = hi;
  const double peak = *std::max_element(count.begin(), count.end());
  const double step = internal::tick_step(peak, 4);
  fr.y1 = std::ceil(peak / step) * step;
  svg = internal::open(fr, ax) + internal::y_grid(fr, false);
  const double w = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) {
    const double x = fr.px(lo + b * w), y = fr.py(count[static_cast<std::size_t>(b)]);
    svg += "<rect x=\"" + internal::f(x) + "\" y=\"" + internal::f(y) + "\" width=\"" + internal::f(std::max(1.0, fr.px(lo + (b + 1) * w) - x - 1)) +
           "\" height=\"" + internal::f(fr.py(0) - y) + "\" fill=\"#1f5fbf\"/>\n";
  }
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4;
    svg += "<text x=\"" + internal::f(fr.px(v)) + "\" y=\"" + internal::f(fr.H - fr.B + 18) + "\" text-anchor=\"middle\">" + internal::label(v, false) + "</text>\n";
  }
  svg += "<line x1=\"" + internal::f(fr.px(median)) + "\" x2=\"" + internal::f(fr.px(median)) + "\" y1=\"" + internal::f(fr.T) + "\" y2=\"" +
         internal::f(fr.H - fr.B) + "\" stroke=\"#d0452f\" stroke-width=\"2\"/><text x=\"" + internal::f(fr.px(median) + 4) + "\" y=\"" +
         internal::f(fr.T + 12) + "\" fill=\"#d0452f\">median " + internal::label(median, false) + " (" + std::to_string(values.size()) +
         " steps)</text>\n";
  return svg + internal::axes_lines(fr) + "</svg>\n";
}

/// The learning curve of a trainer log (log.csv text: header + one row per update): training
/// success and collision rates per update and held-out evaluation success, against policy steps.
/// Columns are found by name (env_steps, success_rate, collision_rate, eval_success).
inline std::string training_curve(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::string line;
  for (std::size_t at = 0; at < csv.size();) {
    const std::size_t end = std::min(csv.find('\n', at), csv.size());
    line = csv.substr(at, end - at);
    at = end + 1;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::size_t a = 0;
    for (std::size_t c; (c = line.find(',', a)) != std::string::npos; a = c + 1) f.push_back(line.substr(a, c - a));
    f.push_back(line.substr(a));
    rows.push_back(f);
  }
  auto col = [&](const std::string& name) -> int {
    if (rows.empty()) return -1;
    for (std::size_t i = 0; i < rows[0].size(); ++i)
      if (rows[0][i] == name) return static_cast<int>(i);
    return -1;
  };
  const int cx = col("env_steps"), cs = col("success_rate"), cc = col("collision_rate"), ce = col("eval_success");
  Series train{"training success", "#999999", {}, {}}, coll{"training collisions", "#d0452f", {}, {}, 1.0},
      eval{"held-out success", "#1f5fbf", {}, {}, 2.5, true};
  auto value = [](const std::vector<std::string>& r, int c) {
    return c >= 0 && c < static_cast<int>(r.size()) && !r[static_cast<std::size_t>(c)].empty() ? std::atof(r[static_cast<std::size_t>(c)].c_str())
                                                                                              : static_cast<double>(NAN);
  };
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double x = value(rows[i], cx);
    train.x.push_back(x), train.y.push_back(value(rows[i], cs));
    coll.x.push_back(x), coll.y.push_back(value(rows[i], cc));
    const double e = value(rows[i], ce);
    if (std::isfinite(e)) eval.x.push_back(x), eval.y.push_back(e);
  }
  return line_chart({"success rate vs policy steps", "policy steps", "rate", true}, {train, coll, eval});
}

}  // namespace plots
