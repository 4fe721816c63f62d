#include "chart_common.hpp"

#include <vtkAxis.h>
#include <vtkBrush.h>
#include <vtkChartLegend.h>
#include <vtkContext2D.h>
#include <vtkContextActor.h>
#include <vtkContextScene.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotLine.h>
#include <vtkPlotPoints.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>
#include <vtkTextRenderer.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace rstdem::viz {

const std::array<Rgb, 8>& okabe_ito() {
  static const std::array<Rgb, 8> p = {Rgb{0, 0, 0},      Rgb{230, 159, 0},  Rgb{86, 180, 233},
                                       Rgb{0, 158, 115},  Rgb{240, 228, 66}, Rgb{0, 114, 178},
                                       Rgb{213, 94, 0},   Rgb{204, 121, 167}};
  return p;
}

Rgb series_colour(std::size_t i) {
  // blue, orange, bluish green, reddish purple, sky blue, vermillion: distinct for all common colour-vision types.
  static const int order[] = {5, 1, 3, 7, 2, 6};
  return okabe_ito()[order[i % 6]];
}

std::size_t count_pixels(const Image& img, Rgb c, int tol) {
  std::size_t n = 0;
  for (std::size_t k = 0; k + 2 < img.rgb.size(); k += 3)
    if (std::abs(img.rgb[k] - c.r) <= tol && std::abs(img.rgb[k + 1] - c.g) <= tol &&
        std::abs(img.rgb[k + 2] - c.b) <= tol)
      ++n;
  return n;
}

std::size_t distinct_colours(const Image& img) {
  std::vector<bool> seen(1 << 15, false);
  std::size_t n = 0;
  for (std::size_t k = 0; k + 2 < img.rgb.size(); k += 3) {
    const int key = (img.rgb[k] >> 3) << 10 | (img.rgb[k + 1] >> 3) << 5 | (img.rgb[k + 2] >> 3);
    if (!seen[key]) {
      seen[key] = true;
      ++n;
    }
  }
  return n;
}

}  // namespace rstdem::viz

namespace {

// A vtkPlot that draws text at data coordinates (curve labels, ff_c lines, intersection marks). vtkChartXY
// has no annotation item; as a plot it gets the chart's data transform, and VTK draws text unscaled at the
// transformed anchor.
class vtkRstdemLabelPlot : public vtkPlot {
public:
  static vtkRstdemLabelPlot* New();
  vtkTypeMacro(vtkRstdemLabelPlot, vtkPlot);
  std::vector<rstdem::viz::detail::TextLabel> labels;

  bool Paint(vtkContext2D* painter) override {
    const vtkRectd ss = this->GetShiftScale();  // the chart shifts/scales data of large magnitude
    for (const auto& l : labels) {
      vtkTextProperty* tp = painter->GetTextProp();
      rstdem::viz::detail::style_text(tp, l.size_px, l.bold, l.colour);
      tp->SetJustification(l.h_justify);
      tp->SetVerticalJustification(l.v_justify);
      painter->DrawString(static_cast<float>((l.x + ss.GetX()) * ss.GetWidth()),
                          static_cast<float>((l.y + ss.GetY()) * ss.GetHeight()), l.text);
    }
    return true;
  }
  void GetBounds(double b[4]) override {
    if (labels.empty()) {
      b[0] = b[2] = 0;
      b[1] = b[3] = 0;
      return;
    }
    b[0] = b[2] = 1e300;
    b[1] = b[3] = -1e300;
    for (const auto& l : labels) {
      b[0] = std::min(b[0], l.x);
      b[1] = std::max(b[1], l.x);
      b[2] = std::min(b[2], l.y);
      b[3] = std::max(b[3], l.y);
    }
  }
};
vtkStandardNewMacro(vtkRstdemLabelPlot);

vtkSmartPointer<vtkTable> xy_table(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw std::invalid_argument("plot: x and y differ in length");
  auto t = vtkSmartPointer<vtkTable>::New();
  vtkNew<vtkFloatArray> ax, ay;
  ax->SetName("x");
  ay->SetName("y");
  t->AddColumn(ax);
  t->AddColumn(ay);
  t->SetNumberOfRows(static_cast<vtkIdType>(x.size()));
  for (std::size_t k = 0; k < x.size(); ++k) {
    t->SetValue(static_cast<vtkIdType>(k), 0, x[k]);
    t->SetValue(static_cast<vtkIdType>(k), 1, y[k]);
  }
  return t;
}

}  // namespace

namespace rstdem::viz::detail {

double font_scale(const FigureOptions& opt) {
  return std::max(0.4, std::min(opt.width / 1600.0, opt.height / 1200.0));
}

void style_text(vtkTextProperty* p, double size_px, bool bold, Rgb c) {
  static const std::string dejavu = [] {
    for (const char* f : {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf"})
      if (std::filesystem::exists(f)) return std::string(f);
    return std::string();
  }();
  static const std::string dejavu_bold = [] {
    for (const char* f : {"/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
                          "/usr/share/fonts/dejavu/DejaVuSans-Bold.ttf"})
      if (std::filesystem::exists(f)) return std::string(f);
    return std::string();
  }();
  const std::string& file = bold && !dejavu_bold.empty() ? dejavu_bold : dejavu;
  if (!file.empty()) {
    p->SetFontFamily(VTK_FONT_FILE);
    p->SetFontFile(file.c_str());
  } else {
    p->SetFontFamilyToArial();
  }
  p->SetFontSize(std::max(8, static_cast<int>(size_px + 0.5)));
  p->SetBold(bold && dejavu_bold.empty());
  p->SetItalic(false);
  p->SetColor(c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

std::pair<double, double> text_extent_px(vtkTextProperty* p, const std::string& text) {
  vtkTextRenderer* renderer = vtkTextRenderer::GetInstance();
  int box[4] = {0, 0, 0, 0};
  if (text.empty() || !renderer || !renderer->GetBoundingBox(p, text, box, 72)) return {0.0, 0.0};
  return {static_cast<double>(box[1] - box[0]), static_cast<double>(box[3] - box[2])};
}

std::string fit_text(vtkTextProperty* p, const std::string& text, double max_width_px) {
  const auto width = [&](const std::string& t) { return text_extent_px(p, t).first; };
  // Greedy: each line takes as many ", "-separated parts as fit.
  std::vector<std::string> parts;
  for (std::size_t from = 0;;) {
    const std::size_t comma = text.find(", ", from);
    if (comma == std::string::npos) {
      parts.push_back(text.substr(from));
      break;
    }
    parts.push_back(text.substr(from, comma + 1 - from));  // keeps the comma, drops the space at the break
    from = comma + 2;
  }
  std::string laid_out, line;
  for (const std::string& part : parts) {
    const std::string longer = line.empty() ? part : line + " " + part;
    if (!line.empty() && width(longer) > max_width_px) {
      laid_out += line + "\n";
      line = part;
    } else {
      line = longer;
    }
  }
  laid_out += line;
  const double widest = width(laid_out);  // of a multi-line text: its widest line
  if (widest > max_width_px) {
    const double size = p->GetFontSize();
    p->SetFontSize(static_cast<int>(std::max(std::floor(size * max_width_px / widest), std::ceil(0.6 * size))));
  }
  return laid_out;
}

void plot_area(const FigureOptions& opt, Margins m, double& w, double& h) {
  const double s = font_scale(opt);
  w = opt.width - (m.left + m.right) * s;
  h = opt.height - (m.top + m.bottom) * s;
}

double nice_ceil(double v) {
  if (!(v > 0)) return 1;
  const double e = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0})
    if (m * e >= v * (1 - 1e-12)) return m * e;
  return 10 * e;
}

vtkSmartPointer<vtkChartXY> make_chart(const FigureOptions& opt, const std::string& default_title,
                                       const std::string& x_title, const std::string& y_title, Margins& m) {
  const double s = font_scale(opt);
  auto chart = vtkSmartPointer<vtkChartXY>::New();
  chart->SetLayoutStrategy(vtkChart::AXES_TO_RECT);
  // The title is centred over the plot area: it must fit in twice the distance from that centre to the nearer
  // edge, and its lines (drawn upwards from the plot's top) in the top margin.
  style_text(chart->GetTitleProperties(), 30 * s, true);
  const double centre = (m.left * s + opt.width - m.right * s) / 2, room = 2 * (std::min(centre, opt.width - centre) - 10 * s);
  const std::string heading = fit_text(chart->GetTitleProperties(), opt.title.empty() ? default_title : opt.title, room);
  chart->SetTitle(heading);
  m.top = std::max(m.top, (text_extent_px(chart->GetTitleProperties(), heading).second + 30 * s) / s);
  double w, h;
  plot_area(opt, m, w, h);
  chart->SetSize(vtkRectf(static_cast<float>(m.left * s), static_cast<float>(m.bottom * s), static_cast<float>(w),
                          static_cast<float>(h)));
  const std::pair<int, const std::string*> axes[] = {{vtkAxis::BOTTOM, &x_title}, {vtkAxis::LEFT, &y_title}};
  for (auto [id, title] : axes) {
    vtkAxis* a = chart->GetAxis(id);
    a->SetTitle(*title);
    style_text(a->GetTitleProperties(), 26 * s, false);
    style_text(a->GetLabelProperties(), kAxisLabelPx * s, false);
    a->GetGridPen()->SetColor(225, 225, 225);
    a->GetPen()->SetWidth(static_cast<float>(2 * s));
  }
  chart->SetShowLegend(true);
  vtkChartLegend* legend = chart->GetLegend();
  legend->SetLabelSize(static_cast<int>(22 * s));
  style_text(legend->GetLabelProperties(), 22 * s, false);
  legend->SetSymbolWidth(static_cast<int>(40 * s));
  legend->GetBrush()->SetColor(255, 255, 255, 230);
  legend->SetDragEnabled(false);
  return chart;
}

void fix_range(vtkChartXY* chart, int axis, double lo, double hi) {
  vtkAxis* a = chart->GetAxis(axis);
  a->SetBehavior(vtkAxis::FIXED);
  a->SetRange(lo, hi);
  // VTK's automatic ticks get crowded on a 1600 px axis (labels overlap); about 8 "nice" ticks read better.
  const double raw = (hi - lo) / 8, e = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10 * e;
  for (double m : {1.0, 2.0, 2.5, 5.0})
    if (m * e >= raw * (1 - 1e-12)) {
      step = m * e;
      break;
    }
  vtkNew<vtkDoubleArray> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step)
    ticks->InsertNextValue(std::abs(t) < 1e-12 * step ? 0.0 : t);
  a->SetCustomTickPositions(ticks);
}

void add_points(vtkChartXY* chart, const std::vector<double>& x, const std::vector<double>& y, Rgb c,
                const std::string& label, int marker, double size_px) {
  if (x.empty()) return;
  auto t = xy_table(x, y);
  vtkPlot* p = chart->AddPlot(vtkChart::POINTS);
  p->SetInputData(t, 0, 1);
  p->SetColor(c.r, c.g, c.b, 255);
  auto* pp = vtkPlotPoints::SafeDownCast(p);
  pp->SetMarkerStyle(marker);
  pp->SetMarkerSize(static_cast<float>(size_px));
  p->SetLabel(label);
  p->SetLegendVisibility(!label.empty());
}

void add_line(vtkChartXY* chart, const std::vector<double>& x, const std::vector<double>& y, Rgb c,
              const std::string& label, double width_px, bool dashed) {
  if (x.size() < 2) return;
  auto t = xy_table(x, y);
  vtkPlot* p = chart->AddPlot(vtkChart::LINE);
  p->SetInputData(t, 0, 1);
  p->SetColor(c.r, c.g, c.b, 255);
  p->SetWidth(static_cast<float>(width_px));
  if (dashed) p->GetPen()->SetLineType(vtkPen::DASH_LINE);
  vtkPlotPoints::SafeDownCast(p)->SetMarkerStyle(vtkPlotPoints::NONE);
  p->SetLabel(label);
  p->SetLegendVisibility(!label.empty());
}

void add_segments(vtkChartXY* chart, const std::vector<double>& x, const std::vector<double>& y, Rgb c,
                  double width_px, bool dashed, const std::string& label) {
  if (x.size() < 2) return;
  auto t = xy_table(x, y);
  auto* p = vtkPlotLine::SafeDownCast(chart->AddPlot(vtkChart::LINE));
  p->SetInputData(t, 0, 1);
  p->SetPolyLine(false);
  p->SetColor(c.r, c.g, c.b, 255);
  p->SetWidth(static_cast<float>(width_px));
  if (dashed) p->GetPen()->SetLineType(vtkPen::DASH_LINE);
  p->SetMarkerStyle(vtkPlotPoints::NONE);
  p->SetLabel(label);
  p->SetLegendVisibility(!label.empty());
}

void add_error_bars(vtkChartXY* chart, const std::vector<double>& at, const std::vector<double>& lo,
                    const std::vector<double>& hi, bool vertical, double cap, Rgb c, double width_px) {
  std::vector<double> xs, ys;
  auto seg = [&](double x0, double y0, double x1, double y1) {
    if (vertical) {
      xs.insert(xs.end(), {x0, x1});
      ys.insert(ys.end(), {y0, y1});
    } else {
      xs.insert(xs.end(), {y0, y1});
      ys.insert(ys.end(), {x0, x1});
    }
  };
  for (std::size_t k = 0; k < at.size(); ++k) {
    if (!std::isfinite(at[k]) || !std::isfinite(lo[k]) || !std::isfinite(hi[k])) continue;
    seg(at[k], lo[k], at[k], hi[k]);
    seg(at[k] - cap, lo[k], at[k] + cap, lo[k]);
    seg(at[k] - cap, hi[k], at[k] + cap, hi[k]);
  }
  add_segments(chart, xs, ys, c, width_px);
}

void add_labels(vtkChartXY* chart, const std::vector<TextLabel>& labels) {
  vtkNew<vtkRstdemLabelPlot> p;
  p->labels = labels;
  p->SetLegendVisibility(false);
  chart->AddPlot(p);
}

Figure render_chart(vtkChartXY* chart, const FigureOptions& opt, vtkAbstractContextItem* extra) {
  OffscreenCanvas canvas(opt.width, opt.height);
  vtkNew<vtkContextActor> actor;
  actor->GetScene()->AddItem(chart);
  if (extra) actor->GetScene()->AddItem(extra);
  vtkNew<vtkRenderer> renderer;
  renderer->SetBackground(1, 1, 1);
  renderer->AddActor(actor);
  canvas.window()->AddRenderer(renderer);
  Figure f;
  f.image = canvas.render();
  vtkAxis* bx = chart->GetAxis(vtkAxis::BOTTOM);
  vtkAxis* ly = chart->GetAxis(vtkAxis::LEFT);
  f.x = {bx->GetMinimum(), bx->GetMaximum()};
  f.y = {ly->GetMinimum(), ly->GetMaximum()};
  return f;
}

}  // namespace rstdem::viz::detail
