// Calibration contour: a KPI (e.g. simulated tau_sh) over two model parameters, with the iso-lines of the
// measured targets and their intersection (the thesis' grid calibration, Table 4.8 / 4.9).
#include <vtkAxis.h>
#include <vtkChartLegend.h>
#include <vtkColorLegend.h>
#include <vtkColorTransferFunction.h>
#include <vtkContext2D.h>
#include <vtkContextScene.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPen.h>
#include <vtkPlotHistogram2D.h>
#include <vtkPlotPoints.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "chart_common.hpp"

namespace rstdem::viz {

using namespace detail;

namespace {

void check_grid(const std::vector<double>& x, const std::vector<double>& y, const std::vector<std::vector<double>>& v) {
  if (x.size() < 2 || y.size() < 2) throw std::invalid_argument("contour: need at least 2 x and 2 y values");
  for (std::size_t k = 1; k < x.size(); ++k)
    if (!(x[k] > x[k - 1])) throw std::invalid_argument("contour: x not strictly increasing");
  for (std::size_t k = 1; k < y.size(); ++k)
    if (!(y[k] > y[k - 1])) throw std::invalid_argument("contour: y not strictly increasing");
  if (v.size() != x.size()) throw std::invalid_argument("contour: values has " + std::to_string(v.size()) +
                                                        " rows, x has " + std::to_string(x.size()) + " values");
  for (const auto& row : v)
    if (row.size() != y.size()) throw std::invalid_argument("contour: a values row does not match the length of y");
}

// Bilinear interpolation on the (non-uniform) grid.
double sample(const std::vector<double>& x, const std::vector<double>& y, const std::vector<std::vector<double>>& v,
              double px, double py) {
  auto cell = [](const std::vector<double>& g, double p) {
    std::size_t i = static_cast<std::size_t>(std::upper_bound(g.begin(), g.end(), p) - g.begin());
    i = std::clamp<std::size_t>(i, 1, g.size() - 1) - 1;
    return std::pair(i, std::clamp((p - g[i]) / (g[i + 1] - g[i]), 0.0, 1.0));
  };
  auto [i, tx] = cell(x, px);
  auto [j, ty] = cell(y, py);
  return (1 - tx) * (1 - ty) * v[i][j] + tx * (1 - ty) * v[i + 1][j] + (1 - tx) * ty * v[i][j + 1] +
         tx * ty * v[i + 1][j + 1];
}

// Viridis (perceptually uniform, colour-blind safe) control points.
const double kViridis[][3] = {{0.267, 0.005, 0.329}, {0.283, 0.141, 0.458}, {0.254, 0.265, 0.530},
                              {0.207, 0.372, 0.553}, {0.164, 0.471, 0.558}, {0.128, 0.567, 0.551},
                              {0.135, 0.659, 0.518}, {0.267, 0.749, 0.441}, {0.478, 0.821, 0.318},
                              {0.741, 0.873, 0.150}, {0.993, 0.906, 0.144}};

// vtkColorLegend keeps its axis (tick labels, title) protected; expose it to set readable fonts.
class vtkRstdemColorLegend : public vtkColorLegend {
public:
  static vtkRstdemColorLegend* New();
  vtkTypeMacro(vtkRstdemColorLegend, vtkColorLegend);
  vtkAxis* axis() { return this->Axis; }
  // The axis is painted by the legend but is not its child; it still needs the scene for its text layout.
  void SetScene(vtkContextScene* scene) override {
    vtkColorLegend::SetScene(scene);
    if (this->Axis) this->Axis->SetScene(scene);
  }
  // A chart updates its children before painting; this legend sits directly in the scene, so update here
  // (builds the colour texture, which Paint needs).
  bool Paint(vtkContext2D* painter) override {
    this->Update();
    return vtkColorLegend::Paint(painter);
  }
};
vtkStandardNewMacro(vtkRstdemColorLegend);

}  // namespace

vtkSmartPointer<vtkColorTransferFunction> viridis(double lo, double hi) {
  auto f = vtkSmartPointer<vtkColorTransferFunction>::New();
  const int n = static_cast<int>(std::size(kViridis));
  if (!(hi > lo)) hi = lo + 1;
  for (int k = 0; k < n; ++k)
    f->AddRGBPoint(lo + (hi - lo) * k / (n - 1), kViridis[k][0], kViridis[k][1], kViridis[k][2]);
  return f;
}

std::vector<Segment2> iso_segments(const std::vector<double>& x, const std::vector<double>& y,
                                   const std::vector<std::vector<double>>& v, double level) {
  check_grid(x, y, v);
  std::vector<Segment2> out;
  if (!std::isfinite(level)) return out;
  for (std::size_t i = 0; i + 1 < x.size(); ++i)
    for (std::size_t j = 0; j + 1 < y.size(); ++j) {
      // Corners counter-clockwise; crossing points on the edges where the sign of (v - level) changes.
      const Point2 c[4] = {{x[i], y[j]}, {x[i + 1], y[j]}, {x[i + 1], y[j + 1]}, {x[i], y[j + 1]}};
      const double f[4] = {v[i][j] - level, v[i + 1][j] - level, v[i + 1][j + 1] - level, v[i][j + 1] - level};
      if (!(std::isfinite(f[0]) && std::isfinite(f[1]) && std::isfinite(f[2]) && std::isfinite(f[3]))) continue;
      std::vector<Point2> cross;
      std::vector<int> edge;
      for (int e = 0; e < 4; ++e) {
        const int a = e, b = (e + 1) % 4;
        if ((f[a] < 0) != (f[b] < 0)) {
          const double t = f[a] / (f[a] - f[b]);
          cross.push_back({c[a].x + t * (c[b].x - c[a].x), c[a].y + t * (c[b].y - c[a].y)});
          edge.push_back(e);
        }
      }
      if (cross.size() == 2) {
        out.push_back({cross[0], cross[1]});
      } else if (cross.size() == 4) {
        // Saddle: decide the pairing by the cell-centre value (the usual asymptotic-decider shortcut).
        const double centre = (f[0] + f[1] + f[2] + f[3]) / 4;
        if ((centre < 0) == (f[0] < 0)) {
          out.push_back({cross[0], cross[1]});
          out.push_back({cross[2], cross[3]});
        } else {
          out.push_back({cross[0], cross[3]});
          out.push_back({cross[1], cross[2]});
        }
      }
    }
  return out;
}

std::vector<Point2> intersections(const std::vector<Segment2>& a, const std::vector<Segment2>& b) {
  std::vector<Point2> out;
  double span = 0;
  for (const auto* set : {&a, &b})
    for (const auto& s : *set) span = std::max({span, std::abs(s.a.x), std::abs(s.a.y), std::abs(s.b.x), std::abs(s.b.y)});
  const double merge = 1e-9 * std::max(span, 1e-300);
  for (const auto& s : a)
    for (const auto& t : b) {
      const double rx = s.b.x - s.a.x, ry = s.b.y - s.a.y, qx = t.b.x - t.a.x, qy = t.b.y - t.a.y;
      const double den = rx * qy - ry * qx;
      if (den == 0) continue;  // parallel
      const double wx = t.a.x - s.a.x, wy = t.a.y - s.a.y;
      const double u = (wx * qy - wy * qx) / den, w = (wx * ry - wy * rx) / den;
      if (u < 0 || u > 1 || w < 0 || w > 1) continue;
      const Point2 p{s.a.x + u * rx, s.a.y + u * ry};
      // Segments of one iso-line share end points, so a crossing at a cell edge is found twice.
      const bool dup = std::any_of(out.begin(), out.end(), [&](const Point2& q) {
        return std::abs(q.x - p.x) <= merge * 1e3 && std::abs(q.y - p.y) <= merge * 1e3;
      });
      if (!dup) out.push_back(p);
    }
  return out;
}

Figure render_contour(const ContourInput& in, const FigureOptions& opt) {
  if (in.fields.empty()) throw std::invalid_argument("contour: no KPI fields");
  for (const auto& f : in.fields) check_grid(in.x, in.y, f.values);
  const double s = font_scale(opt);
  Margins m;
  m.right = 300;  // colour bar
  auto chart = make_chart(opt, "Calibration: " + in.fields[0].label, in.x_name, in.y_name, m);
  const double x0 = in.x.front(), x1 = in.x.back(), y0 = in.y.front(), y1 = in.y.back();
  fix_range(chart, vtkAxis::BOTTOM, x0, x1);
  fix_range(chart, vtkAxis::LEFT, y0, y1);
  chart->GetAxis(vtkAxis::BOTTOM)->SetGridVisible(false);
  chart->GetAxis(vtkAxis::LEFT)->SetGridVisible(false);

  // Colour map of the first field, resampled onto a uniform image (the grid itself need not be uniform).
  const auto& v0 = in.fields[0].values;
  double lo = 1e300, hi = -1e300;
  for (const auto& row : v0)
    for (double d : row)
      if (std::isfinite(d)) lo = std::min(lo, d), hi = std::max(hi, d);
  if (!(hi >= lo)) throw std::invalid_argument("contour: first field has no finite values");
  const int nx = 320, ny = 240;
  vtkNew<vtkImageData> img;
  img->SetDimensions(nx, ny, 1);
  img->SetOrigin(x0, y0, 0);
  img->SetSpacing((x1 - x0) / nx, (y1 - y0) / ny, 1);
  img->AllocateScalars(VTK_DOUBLE, 1);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      *static_cast<double*>(img->GetScalarPointer(i, j, 0)) =
          sample(in.x, in.y, v0, x0 + (i + 0.5) * (x1 - x0) / nx, y0 + (j + 0.5) * (y1 - y0) / ny);
  auto ctf = viridis(lo, hi);
  vtkNew<vtkPlotHistogram2D> heat;
  heat->SetInputData(img);
  heat->SetTransferFunction(ctf);
  heat->SetLegendVisibility(false);
  chart->AddPlot(heat);

  // Thin white iso-lines of the colour-mapped field at "nice" levels, labelled.
  std::vector<TextLabel> labels;
  const double step = nice_ceil((hi - lo) / 8);
  for (double lev = std::ceil(lo / step) * step; lev < hi; lev += step) {
    const auto segs = iso_segments(in.x, in.y, v0, lev);
    if (segs.empty()) continue;
    std::vector<double> xs, ys;
    for (const auto& g : segs) xs.insert(xs.end(), {g.a.x, g.b.x}), ys.insert(ys.end(), {g.a.y, g.b.y});
    add_segments(chart, xs, ys, {255, 255, 255}, 1.5 * s);
    const auto& mid = segs[segs.size() / 2];
    char b[32];
    std::snprintf(b, sizeof b, "%g", lev);
    labels.push_back({(mid.a.x + mid.b.x) / 2, (mid.a.y + mid.b.y) / 2, b, {255, 255, 255}, 17 * s, VTK_TEXT_CENTERED,
                      VTK_TEXT_CENTERED});
  }

  // Target iso-lines: bold black, one dash pattern per field; then their pairwise intersections.
  const int dashes[] = {vtkPen::SOLID_LINE, vtkPen::DASH_LINE, vtkPen::DOT_LINE, vtkPen::DASH_DOT_LINE};
  std::vector<std::vector<Segment2>> targets;
  for (std::size_t k = 0; k < in.fields.size(); ++k) {
    const auto& f = in.fields[k];
    targets.push_back(iso_segments(in.x, in.y, f.values, f.target));
    if (targets.back().empty() || !std::isfinite(f.target)) continue;
    std::vector<double> xs, ys;
    for (const auto& g : targets.back()) xs.insert(xs.end(), {g.a.x, g.b.x}), ys.insert(ys.end(), {g.a.y, g.b.y});
    char b[160];
    std::snprintf(b, sizeof b, "target %g: %s", f.target, f.label.c_str());
    add_segments(chart, xs, ys, {0, 0, 0}, 5 * s, false, b);
    vtkPlot* p = chart->GetPlot(chart->GetNumberOfPlots() - 1);
    p->GetPen()->SetLineType(dashes[k % 4]);
  }
  std::vector<double> ix, iy;
  for (std::size_t a = 0; a < targets.size(); ++a)
    for (std::size_t b = a + 1; b < targets.size(); ++b)
      for (const auto& p : intersections(targets[a], targets[b])) {
        ix.push_back(p.x);
        iy.push_back(p.y);
        char t[96];
        std::snprintf(t, sizeof t, "  (%.3g, %.3g)", p.x, p.y);
        labels.push_back({p.x, p.y, t, {0, 0, 0}, 22 * s, VTK_TEXT_LEFT, VTK_TEXT_BOTTOM, true});
      }
  add_points(chart, ix, iy, okabe_ito()[6], ix.empty() ? "" : "intersection (calibrated set)", vtkPlotPoints::CIRCLE,
             24 * s);
  if (in.fields.size() > 1 && ix.empty())
    labels.push_back({x0 + 0.02 * (x1 - x0), y1 - 0.02 * (y1 - y0), "the target iso-lines do not intersect on this grid",
                      {255, 255, 255}, 22 * s, VTK_TEXT_LEFT, VTK_TEXT_TOP, true});
  add_labels(chart, labels);
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::BOTTOM);

  vtkNew<vtkRstdemColorLegend> bar;
  bar->SetTransferFunction(ctf);
  bar->SetTitle(in.kpi_name);
  bar->SetOrientation(vtkColorLegend::VERTICAL);
  double w, h;
  plot_area(opt, m, w, h);
  bar->SetPosition(vtkRectf(static_cast<float>(opt.width - (m.right - 40) * s), static_cast<float>(m.bottom * s),
                            static_cast<float>(40 * s), static_cast<float>(h)));
  style_text(bar->axis()->GetLabelProperties(), 20 * s);
  style_text(bar->axis()->GetTitleProperties(), 22 * s);
  Figure f = render_chart(chart, opt, bar);
  f.colour = {lo, hi};
  return f;
}

}  // namespace rstdem::viz
