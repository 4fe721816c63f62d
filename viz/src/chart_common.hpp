#pragma once
// Shared chart plumbing for the figure renderers (private to rstdem_viz).
#include <vtkChartXY.h>
#include <vtkSmartPointer.h>

#include <string>
#include <utility>
#include <vector>

#include "rstdem/viz/figures.hpp"

class vtkTextProperty;
class vtkColorTransferFunction;

namespace rstdem::viz {
/// Viridis colour map over [lo, hi] (perceptually uniform, colour-blind safe).
vtkSmartPointer<vtkColorTransferFunction> viridis(double lo, double hi);
}
class vtkAbstractContextItem;

namespace rstdem::viz::detail {

/// Font scale relative to the 1600x1200 default.
double font_scale(const FigureOptions& opt);
/// DejaVu Sans (Greek letters, sub/superscripts) when installed, else VTK's built-in Arial.
void style_text(vtkTextProperty* p, double size_px, bool bold = false, Rgb colour = {0, 0, 0});

/// Width and height in px of `text` drawn with `p` (its font, size and orientation; vtkTextRenderer at 72 dpi, as
/// the figures render). {0, 0} if it cannot be measured.
std::pair<double, double> text_extent_px(vtkTextProperty* p, const std::string& text);
/// `text` (a heading) laid out within `max_width_px` when drawn with `p`: broken into lines after ", " where a line
/// would be wider, then, if a line still is (one long name), the font size reduced to fit, down to 60 % of its
/// size (a heading wider than its figure was drawn cut off at both ends). Returns the text to draw; may change
/// p's font size.
std::string fit_text(vtkTextProperty* p, const std::string& text, double max_width_px);

/// Size of the axes' tick labels at the default figure size (make_chart), px.
constexpr double kAxisLabelPx = 21;

struct Margins {
  double left = 170, bottom = 130, right = 70, top = 100;  ///< px at the default size
};
/// A chart with the axes placed exactly inside `m`, titles set, grid light grey, legend on. `m` in: the margins
/// wanted; out: those used (the top one grows for a title that needs several lines), for plot_area.
vtkSmartPointer<vtkChartXY> make_chart(const FigureOptions& opt, const std::string& default_title,
                                       const std::string& x_title, const std::string& y_title, Margins& m);
inline vtkSmartPointer<vtkChartXY> make_chart(const FigureOptions& opt, const std::string& default_title,
                                              const std::string& x_title, const std::string& y_title) {
  Margins m;
  return make_chart(opt, default_title, x_title, y_title, m);
}
/// Plot-area size in px for `m` (used to make axes equal-aspect).
void plot_area(const FigureOptions& opt, Margins m, double& w_px, double& h_px);
/// Fix an axis range (no auto-rescaling).
void fix_range(vtkChartXY* chart, int axis, double lo, double hi);
/// Smallest "nice" number (1, 2, 2.5, 5 x 10^k) >= v (v > 0).
double nice_ceil(double v);

// Plot helpers; all return the plot so callers can tweak it. Legend entries only when label is non-empty.
void add_points(vtkChartXY* chart, const std::vector<double>& x, const std::vector<double>& y, Rgb c,
                const std::string& label, int marker, double size_px);
void add_line(vtkChartXY* chart, const std::vector<double>& x, const std::vector<double>& y, Rgb c,
              const std::string& label, double width_px, bool dashed = false);
/// Independent segments (x0,y0)-(x1,y1), (x2,y2)-(x3,y3), ... in one plot.
void add_segments(vtkChartXY* chart, const std::vector<double>& x, const std::vector<double>& y, Rgb c,
                  double width_px, bool dashed = false, const std::string& label = {});
/// Vertical (or horizontal) error bars with caps.
void add_error_bars(vtkChartXY* chart, const std::vector<double>& at, const std::vector<double>& lo,
                    const std::vector<double>& hi, bool vertical, double cap_half_width, Rgb c, double width_px);

struct TextLabel {
  double x, y;  ///< data coordinates
  std::string text;
  Rgb colour{0, 0, 0};
  double size_px = 20;
  int h_justify = 0;  ///< VTK_TEXT_LEFT / CENTERED / RIGHT
  int v_justify = 0;  ///< VTK_TEXT_BOTTOM / CENTERED / TOP
  bool bold = false;
};
/// Text drawn at data coordinates inside the plot area.
void add_labels(vtkChartXY* chart, const std::vector<TextLabel>& labels);

/// Render the chart (white background) off-screen; the figure carries the axis ranges drawn.
Figure render_chart(vtkChartXY* chart, const FigureOptions& opt, vtkAbstractContextItem* extra = nullptr);

}  // namespace rstdem::viz::detail
