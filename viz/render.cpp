#include "viz/render.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkColorTransferFunction.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkGlyph3DMapper.h>
#include <vtkImageData.h>
#include <vtkLookupTable.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOutlineSource.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSphereSource.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include "sim/fileio.hpp"
#include "viz/offscreen.hpp"
#include "viz/vtk_output.hpp"

namespace cohpack::viz {

const std::vector<std::string>& camera_presets() {
  static const std::vector<std::string> presets = [] {
    std::vector<std::string> names;
    for (const auto& v : kViewNames) names.emplace_back(v.name);
    return names;
  }();
  return presets;
}

namespace {
// The colour at s in [0, 1] (clamped) of a map given by evenly spaced stops, linearly interpolated.
template <std::size_t N>
void interpolate_stops(const std::array<std::array<double, 3>, N>& stops, double s, double rgb[3]) {
  s = std::clamp(s, 0.0, 1.0) * double(N - 1);
  const std::size_t k = std::min<std::size_t>(std::size_t(s), N - 2);
  const double u = s - double(k);
  for (int c = 0; c < 3; ++c) rgb[c] = (1 - u) * stops[k][c] + u * stops[k + 1][c];
}
}  // namespace

void diverging_rgb(double s, double rgb[3]) {
  // Moreland's cool-warm map (ParaView's default diverging one), 9 stops: blue - white - red.
  static constexpr std::array<std::array<double, 3>, 9> stops = {{{0.2298, 0.2987, 0.7537},
                                                                  {0.3686, 0.4832, 0.8838},
                                                                  {0.5206, 0.6511, 0.9654},
                                                                  {0.6778, 0.7847, 0.9873},
                                                                  {0.8654, 0.8654, 0.8654},
                                                                  {0.9639, 0.7365, 0.6413},
                                                                  {0.9654, 0.5783, 0.4549},
                                                                  {0.8889, 0.3919, 0.3014},
                                                                  {0.7057, 0.0156, 0.1502}}};
  interpolate_stops(stops, std::isfinite(s) ? s : 0.5, rgb);
}

void colormap_rgb(double s, double rgb[3]) {
  // Viridis (matplotlib) sampled at 10 evenly spaced points, linearly interpolated.
  static constexpr std::array<std::array<double, 3>, 10> stops = {{{0.2667, 0.0039, 0.3294},
                                                                   {0.2824, 0.1569, 0.4706},
                                                                   {0.2431, 0.2902, 0.5373},
                                                                   {0.1922, 0.4078, 0.5569},
                                                                   {0.1490, 0.5098, 0.5569},
                                                                   {0.1216, 0.6196, 0.5373},
                                                                   {0.2078, 0.7176, 0.4745},
                                                                   {0.4275, 0.8039, 0.3490},
                                                                   {0.7059, 0.8706, 0.1725},
                                                                   {0.9922, 0.9059, 0.1451}}};
  interpolate_stops(stops, std::isfinite(s) ? s : 0.0, rgb);
}

namespace {
std::string printf_double(const std::string& format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format.c_str(), v == 0 ? 0.0 : v);  // no "-0"
  return buf;
}

// The smallest of 1, 2, 2.5, 5 x 10^k that is at least `raw`.
double nice_step(double raw) {
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0})
    if (m * p >= raw * (1 - 1e-12)) return m * p;
  return 10 * p;
}
}  // namespace

ColourBarLabels colour_bar_labels(double lo, double hi, bool integer, int max_labels) {
  ColourBarLabels out;
  if (!(std::isfinite(lo) && std::isfinite(hi))) return out;
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) {
    out.values = {lo};
    out.format = integer ? "%.0f" : "%.6g";
    out.labels = {printf_double(out.format, lo)};
    out.title_note = "constant";
    return out;
  }
  max_labels = std::max(max_labels, 2);
  double step = nice_step((hi - lo) / double(max_labels - 1));
  if (integer) step = std::max(1.0, std::ceil(step));
  // Offsets from a round reference when the range is narrow against its values.
  const bool offset = !integer && (hi - lo) < 0.01 * std::max(std::abs(lo), std::abs(hi));
  if (offset) {
    const double coarse = nice_step(hi - lo) * 10;  // a round value at or below lo, few digits
    out.reference = std::floor(lo / coarse) * coarse;
    out.title_note = "value - " + printf_double("%.8g", out.reference);
  }
  const double first = std::ceil((lo - out.reference) / step - 1e-9) * step + out.reference;
  for (int k = 0;; ++k) {
    const double v = first + double(k) * step;
    if (v > hi + 1e-9 * step) break;
    out.values.push_back(v);
  }
  if (out.values.empty()) out.values = {lo, hi};
  // The fewest significant digits (at least 2) with which no two labels read alike.
  for (int digits = integer ? 0 : 2; digits <= 17; ++digits) {
    out.format = integer ? "%.0f" : (offset ? "%+." : "%.") + std::to_string(digits) + "g";
    out.labels.clear();
    for (double v : out.values) out.labels.push_back(printf_double(out.format, v - out.reference));
    bool distinct = true;
    for (std::size_t k = 1; k < out.labels.size(); ++k)
      distinct = distinct && out.labels[k] != out.labels[k - 1];
    if (distinct || integer) break;
  }
  return out;
}

namespace {

constexpr double kSceneWidth = 0.82;  // the 3D scene's share of the image width

vtkSmartPointer<vtkLookupTable> make_lut(double lo, double hi, bool diverging = false) {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(256);
  lut->SetRange(lo, hi);
  for (int i = 0; i < 256; ++i) {
    double rgb[3];
    (diverging ? diverging_rgb : colormap_rgb)(i / 255.0, rgb);
    lut->SetTableValue(i, rgb[0], rgb[1], rgb[2], 1.0);
  }
  lut->SetVectorModeToMagnitude();
  return lut;
}

bool is_integer_array(vtkDataArray* a) {
  const int t = a->GetDataType();
  return t != VTK_FLOAT && t != VTK_DOUBLE;
}

// Camera direction (from the focal point towards the camera) and view-up of a preset.
void preset(const std::string& name, double dir[3], double up[3]) {
  const auto set = [](double* v, double x, double y, double z) {
    v[0] = x;
    v[1] = y;
    v[2] = z;
  };
  set(up, 0, 0, 1);
  if (name == "front") {
    set(dir, 0, -1, 0);
  } else if (name == "top") {
    set(dir, 0, 0, 1);
    set(up, 0, 1, 0);
  } else {  // iso
    set(dir, 1.0, -1.6, 0.9);
  }
}

// Zoom and centre the camera so that the corners of `bounds` fill `fill` of the viewport (of
// aspect width / height) in its longer direction. A few passes, as perspective is not linear.
void fit_camera(vtkRenderer* ren, const double bounds[6], double aspect, double fill) {
  vtkCamera* cam = ren->GetActiveCamera();
  for (int pass = 0; pass < 4; ++pass) {
    vtkMatrix4x4* m = cam->GetCompositeProjectionTransformMatrix(aspect, -1, 1);
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (int k = 0; k < 8; ++k) {
      const double p[4] = {bounds[k & 1 ? 1 : 0], bounds[k & 2 ? 3 : 2], bounds[k & 4 ? 5 : 4],
                           1.0};
      double q[4];
      m->MultiplyPoint(p, q);
      for (int a = 0; a < 2; ++a) {
        lo[a] = std::min(lo[a], q[a] / q[3]);
        hi[a] = std::max(hi[a], q[a] / q[3]);
      }
    }
    const double extent = std::max(hi[0] - lo[0], hi[1] - lo[1]);
    if (!(extent > 0)) return;
    double wc[2];
    cam->GetWindowCenter(wc);
    // Shift the picture so the corners' centre lands in the middle of the viewport.
    cam->SetWindowCenter(wc[0] + 0.5 * (lo[0] + hi[0]), wc[1] + 0.5 * (lo[1] + hi[1]));
    cam->Zoom(2.0 * fill / std::max(hi[0] - lo[0], hi[1] - lo[1]));
  }
}

}  // namespace

vtkSmartPointer<vtkImageData> render_particles_image(vtkPolyData* particles, const Box& box,
                                                     const RenderOptions& o) {
  vtkDataArray* array = particles->GetPointData()->GetArray(o.color_by.c_str());
  if (!array) {
    std::string names;
    for (int k = 0; k < particles->GetPointData()->GetNumberOfArrays(); ++k)
      if (const char* n = particles->GetPointData()->GetArrayName(k))
        names += (names.empty() ? "" : ", ") + std::string(n);
    throw InputError("no point array '" + o.color_by + "' to colour by (arrays: " + names + ")");
  }
  if (std::find(camera_presets().begin(), camera_presets().end(), o.camera) ==
      camera_presets().end())
    throw InputError("unknown camera '" + o.camera + "' (expected iso, front or top)");
  const vtkIdType n = particles->GetNumberOfPoints();

  // Colour range: the array's range in this frame (magnitude for vectors).
  double range[2] = {0, 1};
  if (n > 0) array->GetRange(range, array->GetNumberOfComponents() > 1 ? -1 : 0);
  const double data_range[2] = {range[0], range[1]};
  // Values of both signs (a stress with tensile and compressed particles): a diverging map
  // centred on zero, so the sign reads at a glance.
  const bool diverging = range[0] < 0 && range[1] > 0;
  if (diverging) {
    const double m = std::max(-range[0], range[1]);
    range[0] = -m;
    range[1] = m;
  }
  if (!(range[1] > range[0])) {
    const double pad = range[0] != 0 ? 0.05 * std::abs(range[0]) : 1.0;
    range[0] -= pad;
    range[1] += pad;
  }
  vtkSmartPointer<vtkLookupTable> lut = make_lut(range[0], range[1], diverging);

  OffscreenContext ctx(o.width, o.height);
  vtkNew<vtkRenderer> ren;
  ren->SetViewport(0, 0, kSceneWidth, 1);
  ren->SetBackground(1, 1, 1);
  ctx.window()->AddRenderer(ren);

  // Spheres at true radius: a unit sphere scaled by the radius array.
  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(1.0);
  const int res = n <= 2000 ? 20 : n <= 20000 ? 14 : 8;
  sphere->SetThetaResolution(res);
  sphere->SetPhiResolution(res * 2 / 3 + 2);
  vtkNew<vtkGlyph3DMapper> glyphs;
  glyphs->SetInputData(particles);
  glyphs->SetSourceConnection(sphere->GetOutputPort());
  glyphs->SetScaleArray("radius");
  glyphs->SetScaleModeToScaleByMagnitude();
  glyphs->SetScaleFactor(1.0);
  glyphs->ScalingOn();
  glyphs->OrientOff();
  glyphs->SetLookupTable(lut);
  glyphs->SetScalarModeToUsePointFieldData();
  glyphs->SelectColorArray(o.color_by.c_str());
  glyphs->SetColorModeToMapScalars();
  glyphs->ScalarVisibilityOn();
  glyphs->UseLookupTableScalarRangeOn();
  vtkNew<vtkActor> spheres;
  spheres->SetMapper(glyphs);
  spheres->GetProperty()->SetAmbient(0.15);
  spheres->GetProperty()->SetDiffuse(0.85);
  spheres->GetProperty()->SetSpecular(0.15);
  spheres->GetProperty()->SetSpecularPower(30);
  ren->AddActor(spheres);

  // Box outline.
  vtkNew<vtkOutlineSource> outline;
  outline->SetBounds(0, box.lx, 0, box.ly, 0, box.lz);
  vtkNew<vtkPolyDataMapper> outline_mapper;
  outline_mapper->SetInputConnection(outline->GetOutputPort());
  vtkNew<vtkActor> outline_actor;
  outline_actor->SetMapper(outline_mapper);
  outline_actor->GetProperty()->SetColor(0.15, 0.15, 0.15);
  outline_actor->GetProperty()->SetLineWidth(2.0);
  ren->AddActor(outline_actor);

  // Scalar bar with the array name and unit, in a strip on the right: the bar and its labels,
  // and the title written upwards beside it.
  const double font_scale = std::clamp(o.height / 900.0, 0.5, 3.0);
  const std::string unit = frame_array_unit(o.color_by);
  const ColourBarLabels labels =
      n == 0      ? ColourBarLabels{}
      : diverging ? colour_bar_labels(range[0], range[1], is_integer_array(array))
                  : colour_bar_labels(data_range[0], data_range[1], is_integer_array(array));
  const std::string title = o.color_by + (unit.empty() ? "" : " [" + unit + "]") +
                            (array->GetNumberOfComponents() > 1 ? " (magnitude)" : "") +
                            (labels.title_note.empty() ? "" : "\n(" + labels.title_note + ")");
  vtkNew<vtkRenderer> strip;
  strip->SetViewport(kSceneWidth, 0, 1, 1);
  strip->SetBackground(1, 1, 1);
  ctx.window()->AddRenderer(strip);
  vtkNew<vtkScalarBarActor> bar;
  // The labels at colour_bar_labels' values, with its format; for offsets the bar's own table
  // spans value - reference (the colours are the same).
  const vtkSmartPointer<vtkLookupTable> bar_lut =
      make_lut(range[0] - labels.reference, range[1] - labels.reference, diverging);
  bar->SetLookupTable(bar_lut);
  vtkNew<vtkDoubleArray> at;
  for (double v : labels.values) at->InsertNextValue(v - labels.reference);
  bar->SetUseCustomLabels(true);
  bar->SetCustomLabels(at);
  bar->SetLabelFormat(labels.format.empty() ? "%.3g" : labels.format.c_str());
  bar->SetOrientationToVertical();
  bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar->GetPositionCoordinate()->SetValue(0.22, 0.1);
  bar->SetWidth(0.7);
  bar->SetHeight(0.8);
  bar->SetBarRatio(0.22);
  bar->UnconstrainedFontSizeOn();
  bar->GetLabelTextProperty()->SetFontSize(int(18 * font_scale));
  strip->AddViewProp(bar);
  vtkNew<vtkTextActor> bar_title;
  bar_title->SetInput(title.c_str());
  bar_title->GetTextProperty()->SetFontSize(int(21 * font_scale));
  bar_title->GetTextProperty()->SetJustificationToCentered();
  bar_title->GetTextProperty()->SetVerticalJustificationToCentered();
  bar_title->GetTextProperty()->SetOrientation(90);
  bar_title->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar_title->GetPositionCoordinate()->SetValue(0.14, 0.5);
  strip->AddViewProp(bar_title);
  for (vtkTextProperty* tp : {bar->GetLabelTextProperty(), bar_title->GetTextProperty()}) {
    tp->SetColor(0.1, 0.1, 0.1);
    tp->SetFontFamilyToArial();
    tp->BoldOff();
    tp->ItalicOff();
    tp->ShadowOff();
  }

  // Caption: time and particle count.
  std::string caption = o.caption;
  if (caption.empty()) {
    double t = 0;
    if (vtkDataArray* ta = particles->GetFieldData()->GetArray("TimeValue")) t = ta->GetTuple1(0);
    char buf[128];
    std::snprintf(buf, sizeof buf, "t = %.4g s    N = %lld", t, static_cast<long long>(n));
    caption = buf;
  }
  vtkNew<vtkTextActor> text;
  text->SetInput(caption.c_str());
  text->GetTextProperty()->SetFontSize(int(22 * font_scale));
  text->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
  text->GetTextProperty()->SetFontFamilyToArial();
  text->GetTextProperty()->SetBackgroundColor(1, 1, 1);
  text->GetTextProperty()->SetBackgroundOpacity(0.85);
  text->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  text->GetPositionCoordinate()->SetValue(0.03, 0.95);
  ren->AddViewProp(text);

  // Camera: fit the box footprint and the height the particles reach (a settled bed fills only
  // the bottom of a tall box), leaving room on the right for the scalar bar.
  double top = 0;
  for (vtkIdType i = 0; i < n; ++i) {
    double x[3];
    particles->GetPoint(i, x);
    const double r = particles->GetPointData()->GetArray("radius")
                         ? particles->GetPointData()->GetArray("radius")->GetTuple1(i)
                         : 0.0;
    top = std::max(top, x[2] + r);
  }
  if (!(top > 0) || top > box.lz) top = box.lz;
  const double bounds[6] = {0, box.lx, 0, box.ly, 0, top};
  double dir[3], up[3];
  preset(o.camera, dir, up);
  vtkCamera* cam = ren->GetActiveCamera();
  const double c[3] = {0.5 * box.lx, 0.5 * box.ly, 0.5 * top};
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0] + dir[0], c[1] + dir[1], c[2] + dir[2]);
  cam->SetViewUp(up);
  cam->SetViewAngle(20);
  cam->SetParallelProjection(o.camera != "iso");  // front and top: orthographic, like a drawing
  ren->ResetCamera(bounds);
  fit_camera(ren, bounds, kSceneWidth * o.width / double(o.height), 0.88);
  ren->ResetCameraClippingRange(bounds);

  vtkSmartPointer<vtkImageData> image = ctx.capture();
  ctx.window()->RemoveRenderer(strip);
  ctx.window()->RemoveRenderer(ren);
  return image;
}

void render_particles(vtkPolyData* particles, const Box& box, const RenderOptions& o,
                      const std::filesystem::path& png) {
  write_png(render_particles_image(particles, box, o), png);
}

std::pair<int, int> parse_image_size(const std::string& text) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') ||
      w < 16 || h < 16 || w > 8192 || h > 8192)
    throw InputError("image size '" + text +
                     "' is not WxH with W and H in 16..8192 pixels (e.g. 1200x900)");
  return {w, h};
}

int render_frame_command(const std::filesystem::path& frame, const std::string& color_by,
                         const std::string& camera, int width, int height,
                         const std::filesystem::path& out_png) {
  vtkSmartPointer<vtkPolyData> pd = read_vtp(frame);
  if (!pd->GetPointData()->GetArray("radius"))
    throw InputError(frame.string() +
                     " is not a cohpack particle frame: it has no point array "
                     "'radius'");
  if (!pd->GetPointData()->GetArray(color_by.c_str())) {
    std::string names;
    for (int k = 0; k < pd->GetPointData()->GetNumberOfArrays(); ++k)
      if (const char* nm = pd->GetPointData()->GetArrayName(k))
        names += (names.empty() ? "" : ", ") + std::string(nm);
    throw InputError(frame.string() + " has no point array '" + color_by +
                     "' to colour by (its arrays: " + names + ")");
  }
  if (width < 16 || height < 16 || width > 8192 || height > 8192)
    throw InputError("image size " + std::to_string(width) + "x" + std::to_string(height) +
                     " is outside 16..8192 pixels");
  Box box;
  if (vtkDataArray* b = pd->GetFieldData()->GetArray("box");
      b && b->GetNumberOfTuples() * b->GetNumberOfComponents() >= 3) {
    box.lx = b->GetComponent(0, 0);
    box.ly = b->GetNumberOfComponents() >= 3 ? b->GetComponent(0, 1) : b->GetComponent(1, 0);
    box.lz = b->GetNumberOfComponents() >= 3 ? b->GetComponent(0, 2) : b->GetComponent(2, 0);
  } else {  // not written by cohpack: the particles' extent
    double bb[6];
    pd->GetBounds(bb);
    box.lx = bb[1];
    box.ly = bb[3];
    box.lz = bb[5];
  }
  RenderOptions o;
  o.color_by = color_by;
  o.camera = camera;
  o.width = width;
  o.height = height;
  render_particles(pd, box, o, out_png);
  return 0;
}

}  // namespace cohpack::viz
