// Particle bed rendered as spheres (vtkGlyph3DMapper) coloured by a per-particle field, with a scalar bar.
// Displacement since the start of the stage shows the shear band as the layer of large values.
#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkColorTransferFunction.h>
#include <vtkDoubleArray.h>
#include <vtkGlyph3DMapper.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSphereSource.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <stdexcept>

#include "chart_common.hpp"
#include "rstdem/viz/vtk_series.hpp"

namespace rstdem::viz {

using namespace detail;

Figure render_bed(const ParticleFrame& frame, const BedOptions& bed, const FigureOptions& opt) {
  frame.validate();
  if (frame.size() == 0) throw std::invalid_argument("bed: no particles");
  const double s = font_scale(opt);
  auto pd = particles_to_polydata(frame, 0);

  // The colour field in display units (mm, mm/s) so the scalar bar reads naturally.
  std::vector<double> value(frame.size());
  std::string title;
  switch (bed.colour_by) {
    case BedOptions::Colour::displacement:
      if (frame.displacement.empty()) throw std::invalid_argument("bed: frame has no displacement");
      for (std::size_t k = 0; k < frame.size(); ++k) {
        const auto& u = frame.displacement[k];
        value[k] = 1e3 * std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      }
      title = "displacement since\nstage start (mm)";
      break;
    case BedOptions::Colour::velocity:
      if (frame.velocities.empty()) throw std::invalid_argument("bed: frame has no velocities");
      for (std::size_t k = 0; k < frame.size(); ++k) {
        const auto& u = frame.velocities[k];
        value[k] = 1e3 * std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      }
      title = "speed (mm/s)";
      break;
    case BedOptions::Colour::coordination:
      if (frame.coordination.empty()) throw std::invalid_argument("bed: frame has no coordination numbers");
      for (std::size_t k = 0; k < frame.size(); ++k) value[k] = frame.coordination[k];
      title = "coordination number (-)";
      break;
  }
  vtkNew<vtkDoubleArray> colour;
  colour->SetName("colour");
  colour->SetNumberOfTuples(static_cast<vtkIdType>(value.size()));
  for (std::size_t k = 0; k < value.size(); ++k) colour->SetValue(static_cast<vtkIdType>(k), value[k]);
  pd->GetPointData()->AddArray(colour);
  const auto [mn, mx] = std::minmax_element(value.begin(), value.end());
  const double lo = *mn, hi = *mx > *mn ? *mx : *mn + 1;

  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(1.0);  // scaled by radius_m per particle
  sphere->SetThetaResolution(14);
  sphere->SetPhiResolution(10);
  vtkNew<vtkGlyph3DMapper> mapper;
  mapper->SetInputData(pd);
  mapper->SetSourceConnection(sphere->GetOutputPort());
  mapper->SetScaleArray("radius_m");
  mapper->SetScaleModeToScaleByMagnitude();
  mapper->SetScaleFactor(1.0);
  mapper->ScalingOn();
  mapper->SetScalarModeToUsePointFieldData();
  mapper->SelectColorArray("colour");
  auto ctf = viridis(lo, hi);
  mapper->SetLookupTable(ctf);
  mapper->SetScalarRange(lo, hi);
  mapper->ScalarVisibilityOn();
  vtkNew<vtkActor> actor;
  actor->SetMapper(mapper);
  actor->GetProperty()->SetAmbient(0.25);
  actor->GetProperty()->SetDiffuse(0.75);

  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(ctf);
  bar->SetTitle(title.c_str());
  bar->SetNumberOfLabels(6);
  bar->SetLabelFormat("%.3g");
  bar->SetUnconstrainedFontSize(true);
  style_text(bar->GetTitleTextProperty(), 24 * s);
  style_text(bar->GetLabelTextProperty(), 21 * s);
  bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar->SetPosition(0.84, 0.12);
  bar->SetWidth(0.14);
  bar->SetHeight(0.75);
  bar->SetBarRatio(0.3);

  vtkNew<vtkTextActor> heading;
  style_text(heading->GetTextProperty(), 30 * s, true);
  // Centred at 0.42 of the width (over the bed, left of the bar): the heading fits in 0.84 of it.
  heading->SetInput(fit_text(heading->GetTextProperty(), opt.title.empty() ? std::string("Particle bed") : opt.title,
                             0.84 * opt.width - 20 * s)
                        .c_str());
  heading->GetTextProperty()->SetJustificationToCentered();
  heading->GetTextProperty()->SetVerticalJustificationToTop();
  heading->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  heading->SetPosition(0.42, 0.97);

  OffscreenCanvas canvas(opt.width, opt.height);
  vtkNew<vtkRenderer> ren;
  ren->SetBackground(1, 1, 1);
  ren->AddActor(actor);
  ren->AddViewProp(bar);
  ren->AddViewProp(heading);
  ren->SetViewport(0, 0, 1, 1);
  // Side view (z up) so the band across the bed height is visible; the bar sits in the right 16 %.
  vtkCamera* cam = ren->GetActiveCamera();
  double b[6];
  pd->GetBounds(b);
  const double c[3] = {(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2};
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0], c[1] - 1, c[2]);
  cam->SetViewUp(0, 0, 1);
  cam->Azimuth(bed.view_azimuth_deg);
  cam->Elevation(bed.view_elevation_deg);
  cam->OrthogonalizeViewUp();
  ren->ResetCamera();
  cam->Zoom(1.15);
  // Shift the view left so the bed does not sit under the scalar bar.
  ren->SetViewport(0, 0, 1, 1);
  cam->SetWindowCenter(0.16, 0);
  canvas.window()->AddRenderer(ren);
  Figure f;
  f.image = canvas.render();
  f.x = {b[0], b[1]};
  f.y = {b[4], b[5]};
  f.colour = {lo, hi};
  return f;
}

}  // namespace rstdem::viz
