// Yield loci, flow function, parity, residuals and shear-curve charts (vtkChartXY, rendered off-screen).
#include <vtkAxis.h>
#include <vtkChartLegend.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkPlotPoints.h>
#include <vtkStringArray.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "chart_common.hpp"

namespace rstdem::viz {

using namespace detail;

namespace {

double finite_max(std::initializer_list<double> v, double current) {
  for (double d : v)
    if (std::isfinite(d)) current = std::max(current, d);
  return current;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

const Rgb kBlack{0, 0, 0};
const Rgb kGrey{110, 110, 110};

}  // namespace

Figure render_yield_loci(const YieldLociInput& in, const FigureOptions& opt) {
  if (in.series.empty()) throw std::invalid_argument("yield loci: no series");
  const double s = font_scale(opt);
  Margins m;
  auto chart = make_chart(opt, "Yield loci", "normal stress σ (Pa)", "shear stress τ (Pa)", m);

  double xmax = 0, ymax = 0;
  for (const auto& ser : in.series) {
    for (const auto* pts : {&ser.points, &ser.preshear, &ser.trials})
      for (const auto& p : *pts) {
        xmax = finite_max({p.sigma_Pa}, xmax);
        ymax = finite_max({p.tau_Pa, p.ci_high_Pa}, ymax);
      }
    for (const auto& c : ser.circles) {
      xmax = finite_max({c.centre_Pa + c.radius_Pa}, xmax);
      ymax = finite_max({c.radius_Pa}, ymax);
    }
  }
  if (!(xmax > 0) || !(ymax > 0)) throw std::invalid_argument("yield loci: no finite positive data");
  // Equal scales on both axes so Mohr circles are circles and the locus angle is the friction angle.
  double w, h;
  plot_area(opt, m, w, h);
  double xr = nice_ceil(xmax * 1.04), yr = nice_ceil(ymax * 1.15);
  if (yr / h < xr / w) yr = xr * h / w; else xr = yr * w / h;
  fix_range(chart, vtkAxis::BOTTOM, 0, xr);
  fix_range(chart, vtkAxis::LEFT, 0, yr);

  std::vector<MohrCircle> drawn;  // time loci share the t = 0 steady-state circle: draw it once, first colour
  for (std::size_t k = 0; k < in.series.size(); ++k) {
    const auto& ser = in.series[k];
    const Rgb c = series_colour(k);
    for (const auto& circ : ser.circles) {
      if (!std::isfinite(circ.centre_Pa) || !(circ.radius_Pa > 0)) continue;
      const bool dup = std::any_of(drawn.begin(), drawn.end(), [&](const MohrCircle& d) {
        return d.dashed == circ.dashed && std::abs(d.centre_Pa - circ.centre_Pa) <= 1e-3 * circ.radius_Pa &&
               std::abs(d.radius_Pa - circ.radius_Pa) <= 1e-3 * circ.radius_Pa;
      });
      if (dup) continue;
      drawn.push_back(circ);
      std::vector<double> x, y;
      for (int a = 0; a <= 180; ++a) {
        const double t = a * M_PI / 180;
        x.push_back(circ.centre_Pa + circ.radius_Pa * std::cos(t));
        y.push_back(circ.radius_Pa * std::sin(t));
      }
      add_line(chart, x, y, c, "", 2.0 * s, circ.dashed);
    }
    if (std::isfinite(ser.slope) && std::isfinite(ser.tau_c_Pa)) {
      double x1 = 0;
      for (const auto& p : ser.points) x1 = finite_max({p.sigma_Pa}, x1);
      for (const auto& p : ser.preshear) x1 = finite_max({p.sigma_Pa}, x1);
      x1 = std::max(x1 * 1.1, 0.25 * xr);
      add_line(chart, {0, x1}, {ser.tau_c_Pa, ser.tau_c_Pa + ser.slope * x1}, c, "", 3.0 * s);
    }
    std::vector<double> xs, ys, lo, hi, px, py;
    for (const auto& p : ser.points) {
      xs.push_back(p.sigma_Pa);
      ys.push_back(p.tau_Pa);
      lo.push_back(p.ci_low_Pa);
      hi.push_back(p.ci_high_Pa);
    }
    for (const auto& p : ser.preshear) {
      px.push_back(p.sigma_Pa);
      py.push_back(p.tau_Pa);
    }
    std::vector<double> tx, ty;
    for (const auto& p : ser.trials) {
      tx.push_back(p.sigma_Pa);
      ty.push_back(p.tau_Pa);
    }
    add_points(chart, tx, ty, c, "", vtkPlotPoints::PLUS, 10 * s);
    add_error_bars(chart, xs, lo, hi, true, 0.007 * xr, c, 2.5 * s);
    add_points(chart, xs, ys, c, ser.label, vtkPlotPoints::CIRCLE, 16 * s);
    add_points(chart, px, py, c, "", vtkPlotPoints::DIAMOND, 18 * s);
  }
  // Legend for the line styles, which are the same for every colour.
  add_line(chart, {kNaN, kNaN}, {kNaN, kNaN}, kGrey, "fitted locus", 3.0 * s);
  add_line(chart, {kNaN, kNaN}, {kNaN, kNaN}, kGrey, "Mohr circle (steady state)", 2.0 * s);
  add_line(chart, {kNaN, kNaN}, {kNaN, kNaN}, kGrey, "Mohr circle (σc)", 2.0 * s, true);
  add_labels(chart, {{0.01 * xr, 0.985 * yr, "error bars: " + in.ci_label + "; diamonds: preshear; +: single trials", kGrey, 19 * s,
                      VTK_TEXT_LEFT, VTK_TEXT_TOP}});
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  return render_chart(chart, opt);
}

Figure render_flow_function(const std::vector<FlowFunctionPoint>& pts, const FigureOptions& opt) {
  if (pts.empty()) throw std::invalid_argument("flow function: no points");
  const double s = font_scale(opt);
  auto chart = make_chart(opt, "Flow function", "consolidation stress σ₁ (Pa)",
                          "unconfined yield strength σc (Pa)");
  double xmax = 0, ymax = 0;
  for (const auto& p : pts) {
    xmax = finite_max({p.sigma_1_Pa}, xmax);
    ymax = finite_max({p.sigma_c_Pa, p.sigma_c_high_Pa}, ymax);
  }
  if (!(xmax > 0)) throw std::invalid_argument("flow function: no finite sigma_1");
  const double xr = nice_ceil(xmax * 1.25);
  const double yr = nice_ceil(std::max(ymax * 1.15, xr / 10 * 1.2));
  fix_range(chart, vtkAxis::BOTTOM, 0, xr);
  fix_range(chart, vtkAxis::LEFT, 0, yr);

  // Jenike's classes are bounded by straight lines sigma_c = sigma_1 / ff_c through the origin.
  std::vector<TextLabel> labels;
  const struct { double ff; const char* cls; } bands[] = {
      {1, "not flowing | very cohesive"}, {2, "very cohesive | cohesive"}, {4, "cohesive | easy-flowing"},
      {10, "easy-flowing | free-flowing"}};
  for (const auto& b : bands) {
    double x1 = xr, y1 = xr / b.ff;
    if (y1 > yr) {
      y1 = yr;
      x1 = yr * b.ff;
    }
    add_line(chart, {0, x1}, {0, y1}, kGrey, "", 2.0 * s, true);
    labels.push_back({x1 * 0.97, y1 * 0.97, "ffc = " + fmt("%g", b.ff), kBlack, 21 * s, VTK_TEXT_RIGHT,
                      VTK_TEXT_BOTTOM, true});
  }
  // Class names inside their bands, at the geometric mean of the bounding ff_c values.
  const struct { double ff; const char* name; } classes[] = {
      {0.55, "not flowing"}, {1.41, "very cohesive"}, {2.83, "cohesive"}, {6.3, "easy-flowing"}, {25, "free-flowing"}};
  for (const auto& c : classes) {
    const double x = std::min(0.62 * xr, 0.9 * yr * c.ff);
    labels.push_back({x, x / c.ff, c.name, kGrey, 20 * s, VTK_TEXT_CENTERED, VTK_TEXT_CENTERED});
  }
  add_labels(chart, labels);
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const auto& p = pts[k];
    const Rgb c = series_colour(k);
    add_error_bars(chart, {p.sigma_1_Pa}, {p.sigma_c_low_Pa}, {p.sigma_c_high_Pa}, true, 0.007 * xr, c, 2.5 * s);
    std::string lab = p.label;
    if (std::isfinite(p.sigma_c_Pa) && p.sigma_c_Pa > 0) lab += " (ffc = " + fmt("%.2f", p.sigma_1_Pa / p.sigma_c_Pa) + ")";
    add_points(chart, {p.sigma_1_Pa}, {p.sigma_c_Pa}, c, lab, vtkPlotPoints::CIRCLE, 18 * s);
  }
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::LEFT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  return render_chart(chart, opt);
}

namespace {
// Colour index per consolidation time, in increasing time order.
std::map<double, std::size_t> time_colours(const std::vector<ParityPoint>& pts) {
  std::map<double, std::size_t> m;
  for (const auto& p : pts) m.emplace(std::isfinite(p.consolidation_time_h) ? p.consolidation_time_h : -1, 0);
  std::size_t k = 0;
  for (auto& [t, i] : m) i = k++;
  return m;
}
std::string time_label(double t) { return t < 0 ? "time n/a" : "t = " + fmt("%g", t) + " h"; }
}  // namespace

Figure render_parity(const std::vector<ParityPoint>& pts, const FigureOptions& opt) {
  if (pts.empty()) throw std::invalid_argument("parity: no points");
  const double s = font_scale(opt);
  Margins m;
  auto chart = make_chart(opt, "Model vs measurement", "measured τsh (Pa)", "model τsh (Pa)", m);
  double vmax = 0;
  for (const auto& p : pts) vmax = finite_max({p.measured_Pa, p.ci_high_Pa, p.model_Pa}, vmax);
  if (!(vmax > 0)) throw std::invalid_argument("parity: no finite values");
  const double r = nice_ceil(vmax * 1.1);
  double w, h;
  plot_area(opt, m, w, h);
  // Equal scales: the y = x line is the diagonal at 45 degrees.
  fix_range(chart, vtkAxis::BOTTOM, 0, std::max(r, r * w / h));
  fix_range(chart, vtkAxis::LEFT, 0, std::max(r, r * h / w));
  const double big = 2 * std::max(r * w / h, r);
  add_line(chart, {0, big}, {0, big}, kBlack, "model = measured", 2.0 * s);
  add_line(chart, {0, big}, {0, 1.2 * big}, kGrey, "± 20 %", 1.5 * s, true);
  add_line(chart, {0, big}, {0, 0.8 * big}, kGrey, "", 1.5 * s, true);
  for (const auto& [t, ci] : time_colours(pts)) {
    const Rgb c = series_colour(ci);
    std::vector<double> x, y, lo, hi;
    for (const auto& p : pts) {
      const double pt = std::isfinite(p.consolidation_time_h) ? p.consolidation_time_h : -1;
      if (pt != t || !std::isfinite(p.model_Pa) || !std::isfinite(p.measured_Pa)) continue;
      x.push_back(p.measured_Pa);
      y.push_back(p.model_Pa);
      lo.push_back(p.ci_low_Pa);
      hi.push_back(p.ci_high_Pa);
    }
    add_error_bars(chart, y, lo, hi, false, 0.006 * r, c, 2.5 * s);  // horizontal: CI of the measurement
    add_points(chart, x, y, c, time_label(t), vtkPlotPoints::CIRCLE, 16 * s);
  }
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::LEFT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  return render_chart(chart, opt);
}

namespace {

// Margins that hold the residual chart's condition names, rotated by `degrees` and right-justified at their ticks
// k = 0 .. n-1 of an x range [-lead, n - 1 + trail]: below the axis the tallest name, left of the plot the name
// that reaches furthest left of its tick (the first, mostly). Measured with the font and size the axis draws them
// in (vtkTextRenderer), since a fixed margin cut the demo's names ("t0.5h_pre4000Pa_sh1600Pa") off.
Margins margins_for_tick_names(const std::vector<std::string>& names, const FigureOptions& opt, double size_px,
                               double degrees, double lead, double trail) {
  const double s = font_scale(opt);
  Margins m;
  vtkNew<vtkTextProperty> probe;
  style_text(probe, size_px, false);
  probe->SetOrientation(degrees);
  probe->SetJustificationToRight();
  probe->SetVerticalJustificationToCentered();
  const double kGap = 16 * s;  // the axis' tick and label offset, and some white
  const double span = static_cast<double>(names.size()) - 1 + lead + trail;
  double height = 0, left = m.left * s;
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto [width, name_height] = text_extent_px(probe, names[k]);
    height = std::max(height, name_height);
    // Tick k lies at left + frac (W - left - right); its name needs `width + gap` px left of it.
    const double frac = (static_cast<double>(k) + lead) / span;
    left = std::max(left, (width + kGap - frac * (opt.width - m.right * s)) / (1 - frac));
  }
  m.bottom = std::max(m.bottom, (height + 2 * kGap) / s);
  m.left = left / s;
  return m;
}

}  // namespace

Figure render_residuals(const std::vector<ParityPoint>& pts, const FigureOptions& opt) {
  if (pts.empty()) throw std::invalid_argument("residuals: no points");
  const double s = font_scale(opt);
  // Conditions in order of time then normal stress, so the x axis reads like the test matrix.
  std::vector<std::size_t> order(pts.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return std::pair(pts[a].consolidation_time_h, pts[a].sigma_sh_Pa) <
           std::pair(pts[b].consolidation_time_h, pts[b].sigma_sh_Pa);
  });
  constexpr double kLead = 0.7, kTrail = 0.7, kNameDegrees = 60;
  std::vector<std::string> condition_names;
  for (const std::size_t k : order) condition_names.push_back(pts[k].condition);
  Margins m = margins_for_tick_names(condition_names, opt, kAxisLabelPx * s, kNameDegrees, kLead, kTrail);
  auto chart = make_chart(opt, "Residuals per test condition", "", "model − measured τsh (Pa)", m);
  double amax = 0;
  vtkNew<vtkDoubleArray> ticks;
  vtkNew<vtkStringArray> names;
  std::vector<double> bx, blo, bhi;
  std::map<std::size_t, std::vector<double>> in_x, in_y;  // per colour: residuals inside the CI
  std::vector<double> out_x, out_y;
  const auto colours = time_colours(pts);
  for (std::size_t k = 0; k < order.size(); ++k) {
    const auto& p = pts[order[k]];
    ticks->InsertNextValue(static_cast<double>(k));
    names->InsertNextValue(p.condition);
    const double res = p.model_Pa - p.measured_Pa;
    const double lo = p.ci_low_Pa - p.measured_Pa, hi = p.ci_high_Pa - p.measured_Pa;
    amax = finite_max({std::abs(res), std::abs(lo), std::abs(hi)}, amax);
    bx.push_back(static_cast<double>(k));
    blo.push_back(lo);
    bhi.push_back(hi);
    if (!std::isfinite(res)) continue;
    const bool inside = !(std::isfinite(lo) && std::isfinite(hi)) || (res >= lo && res <= hi);
    if (inside) {
      const std::size_t ci = colours.at(std::isfinite(p.consolidation_time_h) ? p.consolidation_time_h : -1);
      in_x[ci].push_back(static_cast<double>(k));
      in_y[ci].push_back(res);
    } else {
      out_x.push_back(static_cast<double>(k));
      out_y.push_back(res);
    }
  }
  if (!(amax > 0)) amax = 1;
  const double r = nice_ceil(amax * 1.2);
  fix_range(chart, vtkAxis::BOTTOM, -kLead, static_cast<double>(order.size()) - 1 + kTrail);
  fix_range(chart, vtkAxis::LEFT, -r, r);
  vtkAxis* xa = chart->GetAxis(vtkAxis::BOTTOM);
  xa->SetCustomTickPositions(ticks, names);
  xa->GetLabelProperties()->SetOrientation(kNameDegrees);
  xa->GetLabelProperties()->SetJustificationToRight();
  xa->GetLabelProperties()->SetVerticalJustificationToCentered();
  xa->SetGridVisible(false);
  add_line(chart, {-1, static_cast<double>(order.size())}, {0, 0}, kBlack, "", 2.0 * s);
  add_error_bars(chart, bx, blo, bhi, true, 0.18, kGrey, 6 * s);
  add_segments(chart, {kNaN, kNaN}, {kNaN, kNaN}, kGrey, 6 * s, false, "measurement CI");
  for (const auto& [t, ci] : colours)
    add_points(chart, in_x[ci], in_y[ci], series_colour(ci), time_label(t) + ", within CI", vtkPlotPoints::CIRCLE,
               18 * s);
  add_points(chart, out_x, out_y, okabe_ito()[6], "outside CI (model fails)", vtkPlotPoints::DIAMOND, 26 * s);
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  return render_chart(chart, opt);
}

Figure render_curves(const CurvesInput& in, const FigureOptions& opt) {
  if (in.series.empty()) throw std::invalid_argument("curves: no series");
  const double s = font_scale(opt);
  auto chart = make_chart(opt, "Shear curves", in.x_title, in.y_title);
  double xmin = 1e300, xmax = -1e300, ymin = 0, ymax = -1e300;
  for (const auto& c : in.series)
    for (std::size_t k = 0; k < c.x.size() && k < c.y.size(); ++k) {
      if (!std::isfinite(c.x[k]) || !std::isfinite(c.y[k])) continue;
      xmin = std::min(xmin, c.x[k]);
      xmax = std::max(xmax, c.x[k]);
      ymin = std::min(ymin, c.y[k]);
      ymax = std::max(ymax, c.y[k]);
    }
  if (!(xmax > xmin)) throw std::invalid_argument("curves: no finite data");
  fix_range(chart, vtkAxis::BOTTOM, xmin, xmax);
  fix_range(chart, vtkAxis::LEFT, ymin < 0 ? -nice_ceil(-ymin * 1.1) : 0, nice_ceil(ymax * 1.1));
  for (std::size_t k = 0; k < in.series.size(); ++k) {
    const auto& c = in.series[k];
    add_line(chart, c.x, c.y, series_colour(c.colour >= 0 ? static_cast<std::size_t>(c.colour) : k), c.label,
             (c.dashed ? 3.0 : 2.5) * s, c.dashed);
  }
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::BOTTOM);
  return render_chart(chart, opt);
}

}  // namespace rstdem::viz
