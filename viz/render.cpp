#include "viz/render.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkColorTransferFunction.h>
#include <vtkCylinderSource.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkFloatArray.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkGlyph3DMapper.h>
#include <vtkImageData.h>
#include <vtkLookupTable.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOpenGLSphereMapper.h>
#include <vtkOutlineSource.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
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
    for (const auto& v : kViewNames)
      if (v.value != View::Cut) names.emplace_back(v.name);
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
  // The fewest significant digits (at least 2) with which no two labels read alike, and for
  // labels from 1 to 999999 at least as many as their integer part has: %g would write 100..400
  // as 1e+02..4e+02.
  double magnitude = 0;
  for (double v : out.values) magnitude = std::max(magnitude, std::abs(v - out.reference));
  int min_digits = 2;
  if (magnitude >= 1 && magnitude < 1e6)
    min_digits = std::max(min_digits, int(std::floor(std::log10(magnitude))) + 1);
  for (int digits = integer ? 0 : min_digits; digits <= 17; ++digits) {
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

void set3(double* v, double x, double y, double z) {
  v[0] = x;
  v[1] = y;
  v[2] = z;
}

// Camera direction (from the focal point towards the camera) and view-up of a preset.
void preset(const std::string& name, double dir[3], double up[3]) {
  set3(up, 0, 0, 1);
  if (name == "front") {
    set3(dir, 0, -1, 0);
  } else if (name == "top") {
    set3(dir, 0, 0, 1);
    set3(up, 0, 1, 0);
  } else {  // iso
    set3(dir, 1.0, -1.6, 0.9);
  }
}

void require_view(const RenderOptions& o) {
  if (!o.cut && std::find(camera_presets().begin(), camera_presets().end(), o.camera) ==
                    camera_presets().end())
    throw InputError("unknown camera '" + o.camera + "' (expected iso, front or top)");
  if (!(o.zoom >= kMinZoom && o.zoom <= kMaxZoom)) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "zoom %g is outside [%g, %g]", o.zoom, kMinZoom, kMaxZoom);
    throw InputError(buf);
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

// ---- the cut-away ---------------------------------------------------------------------------

double cut_position(const Box& box, const CutPlane& cut) {
  return cut.fraction * (cut.axis == CutAxis::X ? box.lx : box.ly);
}

// Whether a centre lies in front of the cut (on the side the camera looks from). A centre on
// the plane (to round-off) stays.
bool in_front(const double x[3], const Box& box, const CutPlane& cut) {
  const double c = cut_position(box, cut);
  const double tol = 1e-9 * std::max(box.lx, box.ly);
  return cut.axis == CutAxis::X ? x[0] > c + tol : x[1] < c - tol;
}

// The part of the box behind the cut: the camera frames it.
void kept_bounds(const Box& box, const CutPlane& cut, double top, double b[6]) {
  const double c = cut_position(box, cut);
  b[0] = 0;
  b[1] = cut.axis == CutAxis::X ? c : box.lx;
  b[2] = cut.axis == CutAxis::Y ? c : 0;
  b[3] = box.ly;
  b[4] = 0;
  b[5] = top;
}

// The particles whose centre is not in front of the cut, with every point array and the
// field data.
vtkSmartPointer<vtkPolyData> behind_cut(vtkPolyData* particles, const Box& box,
                                        const CutPlane& cut) {
  const vtkIdType n = particles->GetNumberOfPoints();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  auto out = vtkSmartPointer<vtkPolyData>::New();
  out->GetPointData()->CopyAllocate(particles->GetPointData(), n);
  for (vtkIdType i = 0; i < n; ++i) {
    double x[3];
    particles->GetPoint(i, x);
    if (in_front(x, box, cut)) continue;
    out->GetPointData()->CopyData(particles->GetPointData(), i, points->InsertNextPoint(x));
  }
  out->SetPoints(points);
  out->GetFieldData()->ShallowCopy(particles->GetFieldData());
  return out;
}

// Looking at the cut face from the removed side, a little from the side and above (about 11
// degrees each), so the face fills the picture with the floor and side-wall layers along its
// edges, and the bed behind it still reads as a solid.
void cut_camera(const CutPlane& cut, double dir[3], double up[3]) {
  set3(up, 0, 0, 1);
  if (cut.axis == CutAxis::X)
    set3(dir, 1.0, -0.2, 0.2);
  else
    set3(dir, 0.2, -1.0, 0.2);
}

std::string cut_caption(const Box& box, const CutPlane& cut) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "cut at %c = %.3g %s (%.3g mm)",
                cut.axis == CutAxis::X ? 'x' : 'y', cut.fraction,
                cut.axis == CutAxis::X ? "lx" : "ly", cut_position(box, cut) * 1e3);
  return buf;
}

// ---- the picture's parts ----------------------------------------------------------------------

// The image being built: the 3D scene on the left, the colour-bar strip on the right; in a
// context of its own, or in a shared one (a movie's frames reuse its compiled shaders).
struct Picture {
  std::optional<OffscreenContext> own;
  OffscreenContext* ctx;
  vtkNew<vtkRenderer> scene, strip;
  double font_scale;
  int width, height;

  Picture(int w, int h, OffscreenContext* shared = nullptr)
      : ctx(shared), font_scale(std::clamp(h / 900.0, 0.5, 3.0)), width(w), height(h) {
    if (!ctx) ctx = &own.emplace(w, h);
    if (ctx->width() != w || ctx->height() != h)
      throw OutputError("a " + std::to_string(w) + " x " + std::to_string(h) +
                        " image cannot be rendered in a context of " +
                        std::to_string(ctx->width()) + " x " + std::to_string(ctx->height()));
    scene->SetViewport(0, 0, kSceneWidth, 1);
    scene->SetBackground(1, 1, 1);
    ctx->window()->AddRenderer(scene);
    strip->SetViewport(kSceneWidth, 0, 1, 1);
    strip->SetBackground(1, 1, 1);
    ctx->window()->AddRenderer(strip);
  }
  vtkSmartPointer<vtkImageData> capture() {
    vtkSmartPointer<vtkImageData> image = ctx->capture();
    ctx->window()->RemoveRenderer(strip);
    ctx->window()->RemoveRenderer(scene);
    return image;
  }
};

void style_text(vtkTextProperty* tp) {
  tp->SetColor(0.1, 0.1, 0.1);
  tp->SetFontFamilyToArial();
  tp->BoldOff();
  tp->ItalicOff();
  tp->ShadowOff();
}

// Points coloured through `colours` by the point array `array`, or (nullptr) in the actor's
// own colour.
void set_colouring(vtkMapper* mapper, vtkScalarsToColors* colours, const char* array) {
  if (colours && array) {
    mapper->SetLookupTable(colours);
    mapper->SetScalarModeToUsePointFieldData();
    mapper->SelectColorArray(array);
    mapper->SetColorModeToMapScalars();
    mapper->ScalarVisibilityOn();
    mapper->UseLookupTableScalarRangeOn();
  } else {
    mapper->ScalarVisibilityOff();
  }
}

// Polygon spheres: a unit sphere scaled by the radius array, fewer facets for more spheres.
vtkSmartPointer<vtkMapper> glyph_mapper(vtkPolyData* particles) {
  const vtkIdType n = particles->GetNumberOfPoints();
  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(1.0);
  const int res = n <= 2000 ? 20 : n <= 20000 ? 14 : 8;
  sphere->SetThetaResolution(res);
  sphere->SetPhiResolution(res * 2 / 3 + 2);
  auto glyphs = vtkSmartPointer<vtkGlyph3DMapper>::New();
  glyphs->SetInputData(particles);
  glyphs->SetSourceConnection(sphere->GetOutputPort());
  glyphs->SetScaleArray("radius");
  glyphs->SetScaleModeToScaleByMagnitude();
  glyphs->SetScaleFactor(1.0);
  glyphs->ScalingOn();
  glyphs->OrientOff();
  return glyphs;
}

// The spheres an opaque render through `ren`'s camera can show at some pixel: front to back,
// a sphere is left out when at every pixel centre it could cover (the box around its outline,
// from the corners of its bounding cube) a sphere kept before it is nearer (in depth along the
// view) than its own nearest point. A kept sphere marks the pixel centres inside its
// cross-section through its centre, parallel to the image plane (which projects to a circle
// inside its outline), with its centre's depth: every ray through them meets its surface before
// that depth. So what is left out is hidden at every pixel and the picture, ambient occlusion
// included (it reads only the visible surfaces), is the same; in a packed bed all but the few
// outer layers are hidden (of a 1e6-sphere bed in the iso view 3.7% are kept), and spheres
// outside the picture (zoomed) are left out too.
std::vector<vtkIdType> unhidden_spheres(vtkPolyData* particles, vtkDataArray* radius,
                                        vtkRenderer* ren) {
  const vtkIdType n = particles->GetNumberOfPoints();
  int w = 0, h = 0, x0 = 0, y0 = 0;
  ren->GetTiledSizeAndOrigin(&w, &h, &x0, &y0);
  if (w < 1 || h < 1 || !radius) {  // nothing to cull against: all of them
    std::vector<vtkIdType> all(static_cast<std::size_t>(n));
    for (vtkIdType i = 0; i < n; ++i) all[std::size_t(i)] = i;
    return all;
  }
  vtkCamera* cam = ren->GetActiveCamera();
  // The projection VTK renders with (vtkOpenGLCamera: the tiled aspect ratio).
  vtkMatrix4x4* m = cam->GetCompositeProjectionTransformMatrix(ren->GetTiledAspectRatio(), -1, 1);
  // The view's axes: the rows of its rotation (right, up, towards the eye).
  vtkMatrix4x4* view = cam->GetViewTransformMatrix();
  double eye[3], dop[3], up[3], right[3], clip[2];
  cam->GetPosition(eye);
  cam->GetClippingRange(clip);
  for (int a = 0; a < 3; ++a) {
    right[a] = view->GetElement(0, a);
    up[a] = view->GetElement(1, a);
    dop[a] = -view->GetElement(2, a);
  }
  // A world point to pixel coordinates (pixel k's centre at k + 0.5); false behind the eye.
  const auto project = [&](const double p[3], double& px, double& py) {
    const double in[4] = {p[0], p[1], p[2], 1.0};
    double q[4];
    m->MultiplyPoint(in, q);
    if (!(q[3] > 0)) return false;
    px = 0.5 * (q[0] / q[3] + 1) * w;
    py = 0.5 * (q[1] / q[3] + 1) * h;
    return true;
  };
  struct Sphere {
    double near;  // depth of its nearest point along the view
    vtkIdType id;
  };
  std::vector<Sphere> order;
  order.reserve(std::size_t(n));
  for (vtkIdType i = 0; i < n; ++i) {
    double c[3];
    particles->GetPoint(i, c);
    const double d = (c[0] - eye[0]) * dop[0] + (c[1] - eye[1]) * dop[1] + (c[2] - eye[2]) * dop[2];
    order.push_back({d - radius->GetTuple1(i), i});
  }
  std::sort(order.begin(), order.end(),
            [](const Sphere& a, const Sphere& b) { return a.near < b.near; });

  // The depth before which every pixel centre is covered; +inf where nothing is yet.
  std::vector<float> depth(std::size_t(w) * std::size_t(h), std::numeric_limits<float>::infinity());
  // Margins for the round-off of this projection against the GPU's, in pixels.
  constexpr double kOuter = 0.25, kInner = 0.05;
  std::vector<vtkIdType> keep;
  for (const Sphere& s : order) {
    double c[3];
    particles->GetPoint(s.id, c);
    const double r = radius->GetTuple1(s.id);
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    bool projectable = s.near > 0;
    for (int k = 0; k < 8 && projectable; ++k) {
      double p[3];
      for (int a = 0; a < 3; ++a)
        p[a] = c[a] + r * ((k & 1 ? 1 : -1) * right[a] + (k & 2 ? 1 : -1) * up[a] +
                           (k & 4 ? 1 : -1) * dop[a]);
      double px = 0, py = 0;
      projectable = project(p, px, py);
      lo[0] = std::min(lo[0], px);
      hi[0] = std::max(hi[0], px);
      lo[1] = std::min(lo[1], py);
      hi[1] = std::max(hi[1], py);
    }
    if (!projectable) {  // at or behind the eye: drawn as it comes, no use as an occluder
      keep.push_back(s.id);
      continue;
    }
    // The pixel centres k + 0.5 inside [lo, hi] widened by the margin, within the picture.
    const int i0 = std::max(0, int(std::ceil(lo[0] - 0.5 - kOuter)));
    const int i1 = std::min(w - 1, int(std::floor(hi[0] - 0.5 + kOuter)));
    const int j0 = std::max(0, int(std::ceil(lo[1] - 0.5 - kOuter)));
    const int j1 = std::min(h - 1, int(std::floor(hi[1] - 0.5 + kOuter)));
    if (i0 > i1 || j0 > j1) continue;  // outside the picture
    bool seen = false;
    for (int j = j0; j <= j1 && !seen; ++j)
      for (int i = i0; i <= i1 && !seen; ++i)
        seen = !(depth[std::size_t(j) * std::size_t(w) + std::size_t(i)] < s.near);
    if (!seen) continue;
    keep.push_back(s.id);
    // Its cross-section: the circle around its centre's image through c + r up. Not for a
    // sphere the clipping planes may cut.
    const double d = s.near + r;
    if (s.near <= clip[0] || d + r >= clip[1]) continue;
    double cx = 0, cy = 0, ux = 0, uy = 0;
    const double top[3] = {c[0] + r * up[0], c[1] + r * up[1], c[2] + r * up[2]};
    if (!project(c, cx, cy) || !project(top, ux, uy)) continue;
    const double rin = std::hypot(ux - cx, uy - cy) * (1 - 1e-6) - kInner;
    if (!(rin > 0)) continue;
    const float fd = float(d) * (1 + 1e-6f);  // rounded up: an upper bound still
    for (int j = std::max(0, int(std::ceil(cy - rin - 0.5)));
         j <= std::min(h - 1, int(std::floor(cy + rin - 0.5))); ++j) {
      const double dy = j + 0.5 - cy, half = std::sqrt(std::max(0.0, rin * rin - dy * dy));
      for (int i = std::max(0, int(std::ceil(cx - half - 0.5)));
           i <= std::min(w - 1, int(std::floor(cx + half - 0.5))); ++i) {
        float& z = depth[std::size_t(j) * std::size_t(w) + std::size_t(i)];
        z = std::min(z, fd);
      }
    }
  }
  std::sort(keep.begin(), keep.end());  // the frame's order, as drawn without culling
  return keep;
}

// Ray-cast spheres (vtkOpenGLSphereMapper) of the radius array's radii at the points `keep` of
// the frame (all when null), coloured by `array` (nullptr: none), on a polydata of their own:
// their points, a vertex cell each (the mapper draws nothing for points without cells), the
// colour array and the radii as floats (VTK 9.1's mapper reads the scale array's memory as
// floats whatever its type: a double array gives garbage radii).
vtkSmartPointer<vtkMapper> imposter_mapper(vtkPolyData* particles, const char* array,
                                           const std::vector<vtkIdType>* keep) {
  constexpr const char* kRadius = "radius_float32";
  vtkDataArray* radius = particles->GetPointData()->GetArray("radius");
  vtkDataArray* colour = array ? particles->GetPointData()->GetArray(array) : nullptr;
  const vtkIdType n = keep ? vtkIdType(keep->size()) : particles->GetNumberOfPoints();
  const auto id = [&](vtkIdType k) { return keep ? (*keep)[std::size_t(k)] : k; };
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(n);
  vtkNew<vtkFloatArray> r;
  r->SetName(kRadius);
  r->SetNumberOfTuples(n);
  vtkNew<vtkCellArray> verts;
  verts->AllocateExact(n, n);
  for (vtkIdType k = 0; k < n; ++k) {
    points->SetPoint(k, particles->GetPoint(id(k)));
    r->SetValue(k, radius ? float(radius->GetTuple1(id(k))) : 0.0f);
    verts->InsertNextCell(1, &k);
  }
  auto input = vtkSmartPointer<vtkPolyData>::New();
  input->SetPoints(points);
  input->SetVerts(verts);
  input->GetPointData()->AddArray(r);
  if (colour) {
    vtkSmartPointer<vtkDataArray> c = vtk::TakeSmartPointer(colour->NewInstance());
    c->SetName(colour->GetName());
    c->SetNumberOfComponents(colour->GetNumberOfComponents());
    c->SetNumberOfTuples(n);
    for (vtkIdType k = 0; k < n; ++k) c->SetTuple(k, id(k), colour);
    input->GetPointData()->AddArray(c);
  }
  auto spheres = vtkSmartPointer<vtkOpenGLSphereMapper>::New();
  spheres->SetInputData(input);
  spheres->SetScaleArray(kRadius);
  return spheres;
}

// Spheres at true radius, drawn by `mapper`, coloured through `colours` by the point array
// `array` (nullptr: the actor's own colour). `opaque_in`: the renderer, its camera placed, that
// they are drawn opaque in; imposters hidden behind others in its picture are then left out
// (unhidden_spheres). nullptr: all are drawn (translucent spheres show those behind them).
vtkSmartPointer<vtkActor> sphere_actor(vtkPolyData* particles, vtkScalarsToColors* colours,
                                       const char* array, SphereMapper mapper,
                                       vtkRenderer* opaque_in) {
  vtkSmartPointer<vtkMapper> m;
  if (mapper == SphereMapper::Glyph) {
    m = glyph_mapper(particles);
  } else if (opaque_in) {
    const std::vector<vtkIdType> keep =
        unhidden_spheres(particles, particles->GetPointData()->GetArray("radius"), opaque_in);
    m = imposter_mapper(particles, colours ? array : nullptr, &keep);
  } else {
    m = imposter_mapper(particles, colours ? array : nullptr, nullptr);
  }
  set_colouring(m, colours, array);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(m);
  actor->GetProperty()->SetAmbient(0.15);
  actor->GetProperty()->SetDiffuse(0.85);
  actor->GetProperty()->SetSpecular(0.15);
  actor->GetProperty()->SetSpecularPower(30);
  return actor;
}

void add_outline(vtkRenderer* ren, const double bounds[6]) {
  vtkNew<vtkOutlineSource> outline;
  outline->SetBounds(bounds[0], bounds[1], bounds[2], bounds[3], bounds[4], bounds[5]);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(outline->GetOutputPort());
  vtkNew<vtkActor> actor;
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(0.15, 0.15, 0.15);
  actor->GetProperty()->SetLineWidth(2.0);
  ren->AddActor(actor);
}

// The colour bar in the strip on the right: the bar and its labels (at `labels`' values, with
// its format; `bar_colours` spans value - labels.reference), and the title written upwards
// beside it.
void add_colour_bar(Picture& pic, vtkScalarsToColors* bar_colours, const ColourBarLabels& labels,
                    const std::string& title) {
  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(bar_colours);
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
  bar->GetLabelTextProperty()->SetFontSize(int(18 * pic.font_scale));
  pic.strip->AddViewProp(bar);
  vtkNew<vtkTextActor> bar_title;
  bar_title->SetInput(title.c_str());
  bar_title->GetTextProperty()->SetFontSize(int(21 * pic.font_scale));
  bar_title->GetTextProperty()->SetJustificationToCentered();
  bar_title->GetTextProperty()->SetVerticalJustificationToCentered();
  bar_title->GetTextProperty()->SetOrientation(90);
  bar_title->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar_title->GetPositionCoordinate()->SetValue(0.14, 0.5);
  pic.strip->AddViewProp(bar_title);
  style_text(bar->GetLabelTextProperty());
  style_text(bar_title->GetTextProperty());
}

void add_caption(Picture& pic, const std::string& caption) {
  vtkNew<vtkTextActor> text;
  text->SetInput(caption.c_str());
  text->GetTextProperty()->SetFontSize(int(22 * pic.font_scale));
  style_text(text->GetTextProperty());
  text->GetTextProperty()->SetBackgroundColor(1, 1, 1);
  text->GetTextProperty()->SetBackgroundOpacity(0.85);
  text->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  if (caption.find('\n') == std::string::npos) {
    text->GetPositionCoordinate()->SetValue(0.03, 0.95);
  } else {  // hanging from the top, however many lines
    text->GetTextProperty()->SetVerticalJustificationToTop();
    text->GetPositionCoordinate()->SetValue(0.03, 0.985);
  }
  pic.scene->AddViewProp(text);
}

// "t = ... s    N = ...": the frame's time and particle count.
std::string time_caption(vtkPolyData* particles) {
  double t = 0;
  if (vtkDataArray* ta = particles->GetFieldData()->GetArray("TimeValue")) t = ta->GetTuple1(0);
  char buf[128];
  std::snprintf(buf, sizeof buf, "t = %.4g s    N = %lld", t,
                static_cast<long long>(particles->GetNumberOfPoints()));
  return buf;
}

// "    zoom 4x" for a zoomed picture (its N is the whole frame's, not the spheres in view).
std::string zoom_note(const RenderOptions& o) {
  if (o.zoom == 1) return "";
  char buf[48];
  std::snprintf(buf, sizeof buf, "    zoom %.3gx", o.zoom);
  return buf;
}

// The height the particles reach (a settled bed fills only the bottom of a tall box); the box
// height when there are none.
double bed_top(vtkPolyData* particles, const Box& box) {
  double top = 0;
  vtkDataArray* radius = particles->GetPointData()->GetArray("radius");
  for (vtkIdType i = 0; i < particles->GetNumberOfPoints(); ++i) {
    double x[3];
    particles->GetPoint(i, x);
    top = std::max(top, x[2] + (radius ? radius->GetTuple1(i) : 0.0));
  }
  return top > 0 && top <= box.lz ? top : box.lz;
}

// Aim the camera along dir (focal point towards camera) at `bounds` and fit them, leaving room
// on the right for the colour bar.
void place_camera(Picture& pic, const double bounds[6], const double dir[3], const double up[3],
                  bool parallel) {
  vtkCamera* cam = pic.scene->GetActiveCamera();
  const double c[3] = {0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
                       0.5 * (bounds[4] + bounds[5])};
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0] + dir[0], c[1] + dir[1], c[2] + dir[2]);
  cam->SetViewUp(up);
  cam->SetViewAngle(20);
  cam->SetParallelProjection(parallel);
  pic.scene->ResetCamera(bounds);
  fit_camera(pic.scene, bounds, kSceneWidth * pic.width / double(pic.height), 0.88);
  pic.scene->ResetCameraClippingRange(bounds);
}

// The camera of options: the cut's, or a preset over the box footprint up to `top`.
void place_camera(Picture& pic, const RenderOptions& o, const Box& box, double top) {
  double bounds[6] = {0, box.lx, 0, box.ly, 0, top};
  double dir[3], up[3];
  if (o.cut) {
    kept_bounds(box, *o.cut, top, bounds);
    cut_camera(*o.cut, dir, up);
  } else {
    preset(o.camera, dir, up);
  }
  // front and top: orthographic, like a drawing
  place_camera(pic, bounds, dir, up, !o.cut && o.camera != "iso");
  if (o.zoom != 1) {
    pic.scene->GetActiveCamera()->Zoom(o.zoom);
    pic.scene->ResetCameraClippingRange(bounds);
  }
}

// The mean of the point array radius (0 when there is none, or no particles).
double mean_radius(vtkPolyData* particles) {
  double sum = 0;
  vtkDataArray* radius = particles->GetPointData()->GetArray("radius");
  const vtkIdType n = radius ? radius->GetNumberOfTuples() : 0;
  for (vtkIdType i = 0; i < n; ++i) sum += radius->GetTuple1(i);
  return n > 0 ? sum / double(n) : 0.0;
}

// Screen-space ambient occlusion on the scene, in units of the mean particle radius: VTK's
// defaults (radius 0.5, bias 0.01, in world units: metres here) are larger than the whole bed.
// The radius reaches across the crevice between two touching spheres and into the layer
// behind (1 radius darkens only the rims, 3 the whole lower layers); the bias keeps a sphere
// from shadowing itself through the position buffer's round-off (0.01 and 0.05 look the same on
// 1000 and 9000 spheres). 128 samples instead of VTK's 32: less mottling on the sphere
// surfaces, for 0.15 s more per 1200 x 900 image on llvmpipe.
constexpr double kSsaoRadius = 2.0, kSsaoBias = 0.01;  // [mean radii]
constexpr unsigned kSsaoSamples = 128;
void add_ambient_occlusion(Picture& pic, double mean_radius) {
  if (!(mean_radius > 0)) return;
  pic.scene->UseSSAOOn();
  pic.scene->SetSSAORadius(kSsaoRadius * mean_radius);
  pic.scene->SetSSAOBias(kSsaoBias * mean_radius);
  pic.scene->SetSSAOKernelSize(kSsaoSamples);
  pic.scene->SSAOBlurOn();
}

void add_box_outline(Picture& pic, const RenderOptions& o, const Box& box) {
  double bounds[6] = {0, box.lx, 0, box.ly, 0, box.lz};
  if (o.cut) kept_bounds(box, *o.cut, box.lz, bounds);
  add_outline(pic.scene, bounds);
}

}  // namespace

vtkSmartPointer<vtkImageData> render_particles_image(vtkPolyData* frame, const Box& box,
                                                     const RenderOptions& o,
                                                     OffscreenContext* context) {
  vtkDataArray* array = frame->GetPointData()->GetArray(o.color_by.c_str());
  if (!array) {
    std::string names;
    for (int k = 0; k < frame->GetPointData()->GetNumberOfArrays(); ++k)
      if (const char* n = frame->GetPointData()->GetArrayName(k))
        names += (names.empty() ? "" : ", ") + std::string(n);
    throw InputError("no point array '" + o.color_by + "' to colour by (arrays: " + names + ")");
  }
  require_view(o);
  const vtkIdType n = frame->GetNumberOfPoints();

  // Colour range: the given one, or the array's range in this frame (magnitude for vectors);
  // with a cut, the whole frame's too, so that its colours read as those of the uncut views.
  double range[2] = {0, 1};
  if (o.color_range) {
    range[0] = (*o.color_range)[0];
    range[1] = (*o.color_range)[1];
  } else if (n > 0) {
    array->GetRange(range, array->GetNumberOfComponents() > 1 ? -1 : 0);
  }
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

  const vtkSmartPointer<vtkPolyData> particles =
      o.cut ? behind_cut(frame, box, *o.cut) : vtkSmartPointer<vtkPolyData>(frame);
  Picture pic(o.width, o.height, context);
  // The camera first: the imposters are culled against it.
  place_camera(pic, o, box, o.view_top > 0 ? o.view_top : bed_top(frame, box));
  pic.scene->AddActor(sphere_actor(particles, lut, o.color_by.c_str(), o.mapper,
                                   o.cull_hidden ? pic.scene.Get() : nullptr));
  add_box_outline(pic, o, box);
  if (o.ssao) add_ambient_occlusion(pic, mean_radius(particles));

  // Scalar bar with the array name and unit; for offsets the bar's own table spans value -
  // reference (the colours are the same).
  const std::string unit = frame_array_unit(o.color_by);
  const ColourBarLabels labels =
      n == 0 && !o.color_range ? ColourBarLabels{}
      : diverging              ? colour_bar_labels(range[0], range[1], is_integer_array(array))
                  : colour_bar_labels(data_range[0], data_range[1], is_integer_array(array));
  const std::string title = o.color_by + (unit.empty() ? "" : " [" + unit + "]") +
                            (array->GetNumberOfComponents() > 1 ? " (magnitude)" : "") +
                            (labels.title_note.empty() ? "" : "\n(" + labels.title_note + ")");
  add_colour_bar(pic, make_lut(range[0] - labels.reference, range[1] - labels.reference, diverging),
                 labels, title);

  std::string caption = o.caption;
  if (caption.empty()) {
    caption = time_caption(frame) + zoom_note(o);
    if (o.cut)
      caption += "\n" + cut_caption(box, *o.cut) + ": " +
                 std::to_string(particles->GetNumberOfPoints()) + " behind it shown";
  }
  add_caption(pic, caption);
  return pic.capture();
}

void render_particles(vtkPolyData* particles, const Box& box, const RenderOptions& o,
                      const std::filesystem::path& png) {
  write_png(render_particles_image(particles, box, o), png);
}

// ---- the force network ------------------------------------------------------------------------

namespace {

struct PairContact {
  std::array<double, 3> a, b;  // the two centres
  double f;                    // net normal force [N]
};

// How the contacts are drawn: each sign of force against its own scale. A contact is strong
// when |f| exceeds the mean |f| of its sign (for compression the strong network of
// analysis::force_network_split); the colours and tube radii saturate at `cap`, the 99th
// percentile of |f| of its sign, so that a few extreme contacts do not wash out the others.
struct NetworkScale {
  analysis::ForceNetworkSplit split;
  double mean_tension = 0;                      // <|f|> over f < 0 [N]
  double compression_cap = 0, tension_cap = 0;  // [N], >= 0

  bool strong(double f) const {
    return f > 0 ? split.compressive > 0 && f > split.mean_compressive : f < 0 && -f > mean_tension;
  }
  // The radius of a strong contact's tube in mean particle radii: from 0.1 at the mean of its
  // sign to 0.4 (compression) or 0.3 (tension) at the cap.
  double tube_radius(double f) const {
    const double mean = f > 0 ? split.mean_compressive : mean_tension;
    const double cap = f > 0 ? compression_cap : tension_cap;
    const double u = cap > mean ? std::clamp((std::abs(f) - mean) / (cap - mean), 0.0, 1.0) : 1.0;
    return 0.1 + (f > 0 ? 0.3 : 0.2) * u;
  }
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size())));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

NetworkScale network_scale(const std::vector<double>& forces) {
  NetworkScale s;
  s.split = analysis::force_network_split(forces);
  std::vector<double> compression, tension;
  for (double f : forces)
    if (f > 0)
      compression.push_back(f);
    else if (f < 0)
      tension.push_back(-f);
  for (double t : tension) s.mean_tension += t / double(tension.size());
  s.compression_cap = percentile(compression, 0.99);
  s.tension_cap = percentile(tension, 0.99);
  return s;
}

// The diverging map with each side over its own range: -tension_cap blue, 0 light grey,
// +compression_cap red, clamped beyond. A side without contacts is left out.
vtkSmartPointer<vtkColorTransferFunction> network_colours(double tension_cap,
                                                          double compression_cap) {
  auto ctf = vtkSmartPointer<vtkColorTransferFunction>::New();
  ctf->SetColorSpaceToRGB();
  ctf->ClampingOn();
  constexpr int kSide = 16;
  for (int k = 0; k <= 2 * kSide; ++k) {
    const double s = k / (2.0 * kSide);  // position on the map
    if ((k < kSide && !(tension_cap > 0)) || (k > kSide && !(compression_cap > 0))) continue;
    const double v = k < kSide ? -tension_cap * (1 - 2 * s) : compression_cap * (2 * s - 1);
    double rgb[3];
    diverging_rgb(s, rgb);
    ctf->AddRGBPoint(v, rgb[0], rgb[1], rgb[2]);
  }
  return ctf;
}

// A cylinder of length 1 and radius 0.5 along x, centred on the origin: the glyph of a contact.
vtkSmartPointer<vtkPolyData> unit_tube() {
  vtkNew<vtkCylinderSource> cyl;  // along y
  cyl->SetHeight(1.0);
  cyl->SetRadius(0.5);
  cyl->SetResolution(16);
  cyl->CappingOn();
  cyl->Update();
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->DeepCopy(cyl->GetOutput());
  // (x, y, z) -> (y, -x, z): a rotation taking the y axis onto x, for points and normals.
  vtkPoints* pts = pd->GetPoints();
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) {
    double p[3];
    pts->GetPoint(i, p);
    pts->SetPoint(i, p[1], -p[0], p[2]);
  }
  if (vtkDataArray* nrm = pd->GetPointData()->GetNormals())
    for (vtkIdType i = 0; i < nrm->GetNumberOfTuples(); ++i) {
      double v[3];
      nrm->GetTuple(i, v);
      nrm->SetTuple3(i, v[1], -v[0], v[2]);
    }
  return pd;
}

// The strong contacts: one glyph each at its midpoint, oriented along it, scaled to its length
// and tube diameter, coloured by its force.
vtkSmartPointer<vtkActor> strong_tubes(const std::vector<const PairContact*>& strong,
                                       const NetworkScale& scale, double mean_radius,
                                       vtkScalarsToColors* colours) {
  vtkNew<vtkPoints> mid;
  mid->SetDataTypeToDouble();
  vtkNew<vtkDoubleArray> axis, size, value;
  axis->SetName("axis");
  axis->SetNumberOfComponents(3);
  size->SetName("size");
  size->SetNumberOfComponents(3);
  value->SetName("net_normal_force");
  for (const PairContact* p : strong) {
    double d[3];
    for (int k = 0; k < 3; ++k) d[k] = p->b[k] - p->a[k];
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(len > 0)) continue;
    const double r = scale.tube_radius(p->f) * mean_radius;
    mid->InsertNextPoint(0.5 * (p->a[0] + p->b[0]), 0.5 * (p->a[1] + p->b[1]),
                         0.5 * (p->a[2] + p->b[2]));
    axis->InsertNextTuple(d);
    size->InsertNextTuple3(len, 2 * r, 2 * r);
    value->InsertNextValue(p->f);
  }
  vtkNew<vtkPolyData> glyph_points;
  glyph_points->SetPoints(mid);
  glyph_points->GetPointData()->AddArray(axis);
  glyph_points->GetPointData()->AddArray(size);
  glyph_points->GetPointData()->AddArray(value);
  vtkNew<vtkGlyph3DMapper> glyphs;
  glyphs->SetInputData(glyph_points);
  glyphs->SetSourceData(unit_tube());
  glyphs->SetOrientationArray("axis");
  glyphs->SetOrientationModeToDirection();
  glyphs->OrientOn();
  glyphs->SetScaleArray("size");
  glyphs->SetScaleModeToScaleByVectorComponents();
  glyphs->ScalingOn();
  glyphs->SetLookupTable(colours);
  glyphs->SetScalarModeToUsePointFieldData();
  glyphs->SelectColorArray("net_normal_force");
  glyphs->SetColorModeToMapScalars();
  glyphs->ScalarVisibilityOn();
  glyphs->UseLookupTableScalarRangeOn();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(glyphs);
  actor->GetProperty()->SetAmbient(0.25);
  actor->GetProperty()->SetDiffuse(0.75);
  actor->GetProperty()->SetSpecular(0.1);
  return actor;
}

// The weak contacts: thin lines (a pixel or two at any size: sub-pixel tubes would break up),
// coloured by their force, which the map draws pale.
vtkSmartPointer<vtkActor> weak_lines(const std::vector<const PairContact*>& weak,
                                     vtkScalarsToColors* colours, double line_width) {
  vtkNew<vtkPoints> ends;
  ends->SetDataTypeToDouble();
  vtkNew<vtkCellArray> lines;
  vtkNew<vtkDoubleArray> value;
  value->SetName("net_normal_force");
  for (const PairContact* p : weak) {
    const vtkIdType ids[2] = {ends->InsertNextPoint(p->a.data()),
                              ends->InsertNextPoint(p->b.data())};
    lines->InsertNextCell(2, ids);
    value->InsertNextValue(p->f);
  }
  vtkNew<vtkPolyData> pd;
  pd->SetPoints(ends);
  pd->SetLines(lines);
  pd->GetCellData()->AddArray(value);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(pd);
  mapper->SetLookupTable(colours);
  mapper->SetScalarModeToUseCellFieldData();
  mapper->SelectColorArray("net_normal_force");
  mapper->SetColorModeToMapScalars();
  mapper->ScalarVisibilityOn();
  mapper->UseLookupTableScalarRangeOn();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetLineWidth(float(line_width));
  actor->GetProperty()->LightingOff();
  return actor;
}

}  // namespace

vtkSmartPointer<vtkImageData> render_force_network_image(vtkPolyData* particles,
                                                         vtkPolyData* contacts, const Box& box,
                                                         const RenderOptions& o) {
  vtkDataArray* fnet = contacts->GetCellData()->GetArray("net_normal_force");
  if (!fnet)
    throw InputError("the contacts have no cell array 'net_normal_force' to draw the network by");
  require_view(o);
  vtkDataArray* wall = contacts->GetCellData()->GetArray("wall");

  // The pair contacts, and the scale of the whole frame's (a cut shows a part of them).
  std::vector<PairContact> pairs;
  std::vector<double> forces;
  for (vtkIdType c = 0; c < contacts->GetNumberOfCells(); ++c) {
    if (wall && wall->GetTuple1(c) != 0) continue;
    vtkIdType np = 0;
    const vtkIdType* ids = nullptr;
    contacts->GetCellPoints(c, np, ids);
    if (np != 2) continue;
    PairContact p;
    contacts->GetPoint(ids[0], p.a.data());
    contacts->GetPoint(ids[1], p.b.data());
    p.f = fnet->GetTuple1(c);
    forces.push_back(p.f);
    pairs.push_back(p);
  }
  const NetworkScale scale = network_scale(forces);
  std::vector<const PairContact*> strong, weak;
  for (const PairContact& p : pairs) {
    if (o.cut && (in_front(p.a.data(), box, *o.cut) || in_front(p.b.data(), box, *o.cut))) continue;
    (scale.strong(p.f) ? strong : weak).push_back(&p);
  }
  const double radius = mean_radius(particles);
  const vtkSmartPointer<vtkColorTransferFunction> colours =
      network_colours(scale.tension_cap, scale.compression_cap);

  Picture pic(o.width, o.height);
  pic.scene->AddActor(strong_tubes(strong, scale, radius, colours));
  pic.scene->AddActor(weak_lines(weak, colours, 1.5 * pic.font_scale));
  // The particles as faint context: translucent, light grey. One colour and opacity for all,
  // so blending them unsorted (no depth peeling, 8x slower on llvmpipe) gives the same picture.
  const vtkSmartPointer<vtkPolyData> kept =
      o.cut ? behind_cut(particles, box, *o.cut) : vtkSmartPointer<vtkPolyData>(particles);
  vtkSmartPointer<vtkActor> ghosts = sphere_actor(kept, nullptr, nullptr, o.mapper, nullptr);
  ghosts->GetProperty()->SetColor(0.55, 0.6, 0.65);
  ghosts->GetProperty()->SetOpacity(0.12);
  ghosts->GetProperty()->SetSpecular(0);
  pic.scene->AddActor(ghosts);
  add_box_outline(pic, o, box);

  // The bar spans the two caps; the contacts beyond them have its end colours.
  const double lo = -scale.tension_cap,
               hi = scale.compression_cap > 0 || lo < 0 ? scale.compression_cap : 1.0;
  const ColourBarLabels labels = colour_bar_labels(lo, hi, false);
  add_colour_bar(pic, colours, labels,
                 "net_normal_force [N]\n(compression > 0; tubes: |f| above the mean of its sign)");

  std::string caption = o.caption;
  if (caption.empty()) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "force network: %zu pair contacts, %zu tensile\n%zu of the %zu compressive "
                  "strong (f > <f> = %.3g N): %.0f%% of the load",
                  pairs.size(), scale.split.tensile, scale.split.strong, scale.split.compressive,
                  scale.split.mean_compressive, 100 * scale.split.strong_fraction_load);
    caption = time_caption(particles) + zoom_note(o) + "\n" + buf;
    if (o.cut) {
      std::snprintf(buf, sizeof buf, ": the %zu contacts behind it", strong.size() + weak.size());
      caption += "\n" + cut_caption(box, *o.cut) + buf;
    }
  }
  add_caption(pic, caption);
  place_camera(pic, o, box, bed_top(particles, box));
  return pic.capture();
}

void render_force_network(vtkPolyData* particles, vtkPolyData* contacts, const Box& box,
                          const RenderOptions& o, const std::filesystem::path& png) {
  write_png(render_force_network_image(particles, contacts, box, o), png);
}

Box frame_box(vtkPolyData* frame) {
  Box box;
  if (vtkDataArray* b = frame->GetFieldData()->GetArray("box");
      b && b->GetNumberOfTuples() * b->GetNumberOfComponents() >= 3) {
    box.lx = b->GetComponent(0, 0);
    box.ly = b->GetNumberOfComponents() >= 3 ? b->GetComponent(0, 1) : b->GetComponent(1, 0);
    box.lz = b->GetNumberOfComponents() >= 3 ? b->GetComponent(0, 2) : b->GetComponent(2, 0);
  } else {  // not written by cohpack: the particles' extent
    double bb[6];
    frame->GetBounds(bb);
    box.lx = bb[1];
    box.ly = bb[3];
    box.lz = bb[5];
  }
  return box;
}

RenderAgreement compare_renders(vtkImageData* a, vtkImageData* b) {
  int da[3], db[3];
  a->GetDimensions(da);
  b->GetDimensions(db);
  if (da[0] != db[0] || da[1] != db[1] || da[2] != 1 || db[2] != 1)
    throw std::invalid_argument("compare_renders: images of different sizes");
  const int ca = a->GetNumberOfScalarComponents(), cb = b->GetNumberOfScalarComponents();
  if (a->GetScalarType() != VTK_UNSIGNED_CHAR || b->GetScalarType() != VTK_UNSIGNED_CHAR ||
      ca < 3 || cb < 3)
    throw std::invalid_argument("compare_renders: images are not 8-bit RGB");
  // The scene viewport, below the caption (which hangs from the top, up to ~12% of the height).
  const int w = int(kSceneWidth * da[0]), h = int(0.88 * da[1]);
  const auto white = [](const unsigned char* p) { return p[0] > 250 && p[1] > 250 && p[2] > 250; };
  long both = 0, either = 0;
  double sum = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto* p = static_cast<const unsigned char*>(a->GetScalarPointer(x, y, 0));
      const auto* q = static_cast<const unsigned char*>(b->GetScalarPointer(x, y, 0));
      const bool in_a = !white(p), in_b = !white(q);
      both += in_a && in_b;
      either += in_a || in_b;
      for (int c = 0; c < 3; ++c) sum += std::abs(int(p[c]) - int(q[c]));
    }
  RenderAgreement r;
  r.silhouette_iou = either > 0 ? double(both) / double(either) : 1.0;
  r.mean_difference = w > 0 && h > 0 ? sum / (3.0 * 255.0 * double(w) * double(h)) : 0.0;
  return r;
}

SphereMapper parse_sphere_mapper(const std::string& text, const std::string& flag) {
  if (text == "imposter") return SphereMapper::Imposter;
  if (text == "glyph") return SphereMapper::Glyph;
  throw InputError(flag + " '" + text + "': expected imposter or glyph");
}

double parse_zoom(const std::string& text, const std::string& flag) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v) || v < kMinZoom || v > kMaxZoom) {
    char range[64];
    std::snprintf(range, sizeof range, "a number in [%g, %g]", kMinZoom, kMaxZoom);
    throw InputError(flag + " '" + text + "': expected " + range +
                     " (the camera's zoom on the whole bed, e.g. 4)");
  }
  return v;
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

CutPlane parse_cut(const std::string& text, const std::string& flag) {
  const auto bad = [&](const std::string& why) {
    return InputError(flag + " '" + text + "': " + why +
                      " (expected AXIS=FRACTION: AXIS x or y, a vertical plane, FRACTION in [0, "
                      "1] of the box length, e.g. x=0.5)");
  };
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos) throw bad("no '='");
  const std::string axis = text.substr(0, eq), number = text.substr(eq + 1);
  CutPlane cut;
  if (axis == "x" || axis == "X")
    cut.axis = CutAxis::X;
  else if (axis == "y" || axis == "Y")
    cut.axis = CutAxis::Y;
  else
    throw bad("the axis '" + axis + "' is not x or y");
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(number, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != number.size() || !std::isfinite(v))
    throw bad("the fraction '" + number + "' is not a number");
  if (v < 0 || v > 1) throw bad("the fraction " + number + " is outside [0, 1]");
  cut.fraction = v;
  return cut;
}

namespace {
// frames/particles_NNNNNN.vtp -> frames/contacts_NNNNNN.vtp, written with it.
std::filesystem::path contacts_beside(const std::filesystem::path& frame) {
  std::string name = frame.filename().string();
  if (name.rfind("particles_", 0) != 0)
    throw InputError(frame.string() +
                     ": --network needs a particle frame named particles_NNNNNN.vtp, with the "
                     "contacts_NNNNNN.vtp of the same frame beside it");
  name.replace(0, 9, "contacts");
  const std::filesystem::path contacts = frame.parent_path() / name;
  if (!std::filesystem::exists(contacts))
    throw InputError(frame.string() + ": --network needs the contacts of this frame, " +
                     contacts.string() +
                     ", which does not exist (a run with [output] contacts "
                     "= false writes none)");
  return contacts;
}
}  // namespace

int render_frame_command(const std::filesystem::path& frame, const std::string& color_by,
                         const std::string& camera, int width, int height,
                         const std::filesystem::path& out_png, const FrameView& view) {
  vtkSmartPointer<vtkPolyData> pd = read_vtp(frame);
  if (!pd->GetPointData()->GetArray("radius"))
    throw InputError(frame.string() +
                     " is not a cohpack particle frame: it has no point array "
                     "'radius'");
  if (!view.network && !pd->GetPointData()->GetArray(color_by.c_str())) {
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
  const Box box = frame_box(pd);
  RenderOptions o;
  o.color_by = color_by;
  o.camera = camera;
  o.width = width;
  o.height = height;
  o.cut = view.cut;
  o.ssao = view.ssao;
  o.mapper = view.mapper;
  o.zoom = view.zoom;
  if (!view.network) {
    render_particles(pd, box, o, out_png);
    return 0;
  }
  const std::filesystem::path contacts_file = contacts_beside(frame);
  const vtkSmartPointer<vtkPolyData> contacts = read_vtp(contacts_file);
  if (!contacts->GetCellData()->GetArray("net_normal_force"))
    throw InputError(contacts_file.string() +
                     " has no cell array 'net_normal_force' (not a cohpack contacts frame, or "
                     "one written before that array existed)");
  render_force_network(pd, contacts, box, o, out_png);
  return 0;
}

}  // namespace cohpack::viz
