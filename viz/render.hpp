#pragma once
// Headless pictures of a particle frame: spheres at true radius coloured by a point array, a
// scalar bar with the array's name and unit, the box outline, fixed camera presets. PNG output.
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "sim/neighbour_list.hpp"
#include "viz/viz.hpp"

class vtkImageData;
class vtkPolyData;

namespace cohpack::viz {

class OffscreenContext;  // viz/offscreen.hpp

// The camera presets: "iso", "front" (looking along +y), "top" (looking down -z).
const std::vector<std::string>& camera_presets();

struct RenderOptions {
  std::string color_by = "pressure";  // a point array of the frame
  std::string camera = "iso";
  int width = 1200, height = 900;  // [px]
  std::string caption;             // text at the top left; empty: "t = ... s   N = ..."
  // Set: the cut-away view (viz.hpp): the spheres in front of the plane left out, the camera
  // facing the cut from slightly above (`camera` is not used).
  std::optional<CutPlane> cut;
  // Screen-space ambient occlusion (vtkSSAOPass, through vtkRenderer's UseSSAO) on the spheres:
  // it darkens the crevices between touching spheres, so the packing reads in depth. Its radius
  // and bias are set from the particles' mean radius (render.cpp: kSsaoRadius, kSsaoBias).
  // The force network does not use it (its spheres are translucent context).
  bool ssao = true;
  // The colour range [lo, hi] (a movie keeps one over its whole series); unset: this frame's.
  std::optional<std::array<double, 2>> color_range;
  // The height from the floor that the camera frames (a movie keeps one); 0: this frame's bed
  // top.
  double view_top = 0;
  // How the spheres are drawn (viz.hpp): imposters by default, the same picture as polygon
  // glyphs to within a few levels per channel at a fraction of the time and memory.
  SphereMapper mapper = SphereMapper::Imposter;
  // Imposters only: leave out the spheres hidden behind others at every pixel (render.cpp,
  // unhidden_spheres), the same picture for a fraction of the work on a large bed. false draws
  // every sphere (to check that).
  bool cull_hidden = true;
  // Zoom on the camera fitted to the box (or the cut), towards the middle of the picture: 4
  // shows a quarter of the width, so a large bed's spheres are several pixels wide. In
  // [kMinZoom, kMaxZoom] (viz.hpp).
  double zoom = 1;
};

// How closely two renders of one frame agree: the silhouettes (the pixels that are not the white
// background) compared as sets, and the colours pixel by pixel. Over the scene part of the image
// (left of the colour-bar strip, below the caption), which holds the particles.
struct RenderAgreement {
  double silhouette_iou = 0;   // |A and B| / |A or B| of the non-white pixels, 1 if both empty
  double mean_difference = 0;  // mean |a - b| over all pixels and the 3 channels, in [0, 1]
};
// Throws std::invalid_argument when the images differ in size or are not 8-bit RGB(A).
RenderAgreement compare_renders(vtkImageData* a, vtkImageData* b);

// The labels of a colour bar over [lo, hi]: "nice" round values (steps of 1, 2, 2.5 or 5 x 10^k)
// written with just enough digits that no two read alike. A narrow range (its width under 1% of
// its magnitude) is labelled as offsets from a round reference, named in `title_note` ("value -
// 1.36e-07"), so 1.3600e-07..1.3607e-07 does not read as five times "1.36e-07". A constant
// (lo == hi) gets its one value. Integer arrays get integer ticks only.
struct ColourBarLabels {
  std::vector<double> values;       // where each label sits, in [lo, hi], increasing
  std::vector<std::string> labels;  // the text at each: format applied to value - reference
  std::string format;               // the printf format of every label ("%.3g", "%+.2g", ...)
  double reference = 0;             // subtracted from the values before printing
  std::string title_note;           // added to the title ("" when the labels are the values)
};
ColourBarLabels colour_bar_labels(double lo, double hi, bool integer, int max_labels = 6);

// The viridis colour of a value in [0, 1] (the colour map of the renders), RGB in [0, 1].
// diverging_rgb: the cool-warm map (blue, white at 0.5, red) used when values of both signs occur.
void diverging_rgb(double s, double rgb[3]);
void colormap_rgb(double s, double rgb[3]);

// Render a particle frame (as written by particles_polydata) inside `box`. Colours span
// options.color_range, or the array's range in this frame (vectors by magnitude). `context`:
// render into this one (of the options' size; a series of frames then compiles its shaders
// once), nullptr: a context of its own. Throws InputError when the frame has no such point
// array or the camera is unknown, OutputError when OSMesa fails.
vtkSmartPointer<vtkImageData> render_particles_image(vtkPolyData* particles, const Box& box,
                                                     const RenderOptions& options,
                                                     OffscreenContext* context = nullptr);
// The same, written as a PNG atomically. Throws OutputError naming the file.
void render_particles(vtkPolyData* particles, const Box& box, const RenderOptions& options,
                      const std::filesystem::path& png);

// The force network of a frame: the pair contacts of `contacts` (as written by
// contacts_polydata; wall contacts left out) from centre to centre, coloured by their
// net_normal_force f on a diverging map (tension blue, 0 light grey, compression red), each sign
// over its own range up to its 99th percentile of |f| (beyond it, the end colour). Strong
// contacts, |f| above the mean of their sign (for compression the strong network of
// analysis::force_network_split), are tubes whose radius grows with |f| from 0.1 mean radii to
// 0.4 (compression) or 0.3 (tension) at that percentile; weak ones thin lines. The particles
// are faint translucent context; the caption gives the strong/weak split. With options.cut,
// only the contacts between particles behind the plane. options.color_by is not used. Throws
// InputError when `contacts` has no cell array net_normal_force or the camera is unknown,
// OutputError when OSMesa fails.
vtkSmartPointer<vtkImageData> render_force_network_image(vtkPolyData* particles,
                                                         vtkPolyData* contacts, const Box& box,
                                                         const RenderOptions& options);
void render_force_network(vtkPolyData* particles, vtkPolyData* contacts, const Box& box,
                          const RenderOptions& options, const std::filesystem::path& png);

// The box of a frame: its field data `box` (lx, ly, lz), or for a frame not written by cohpack
// the particles' extent from the origin.
Box frame_box(vtkPolyData* frame);

// render_frame_command (the `cohpack render` command) is declared in viz/viz.hpp.

}  // namespace cohpack::viz
