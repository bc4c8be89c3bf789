#pragma once
// The entry points of viz/ for app/ (no VTK headers needed to include this one).
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "sim/analysis.hpp"
#include "sim/run.hpp"
#include "sim/scene.hpp"
#include "voronoi/voronoi.hpp"

namespace cohpack::viz {

// The run's outputs under out_dir, frame by frame (README.md lists them):
//   frames/particles_NNNNNN.vtp + particles.pvd   ([output] frames)
//   frames/contacts_NNNNNN.vtp  + contacts.pvd    ([output] contacts)
//   box.vtp (with frames or contacts), open_in_paraview.py (with frames)
//   renders/initial.png, renders/final.png, renders/frame_NNNNNN.png every render_every-th
//   frame; the first camera of [output] views under those names, the others as
//   ..._<view>.png; at the final frame renders/force_network.png, and renders/cut.png when
//   views holds "cut"                   ([output] snapshots, color_by, image size, ssao)
//   plots/{rdf,force_distribution,coordination,porosity_profile,contact_force_pdf,
//   local_solid_fraction}.{png,csv} at the final frame  ([output] plots)
// (renders/settling.ogv is made from the frames on disk once the run has ended:
// viz/movie.hpp, write_run_movie.)
// The .pvd files are rewritten atomically after every frame, so a run stopped at any moment
// leaves valid series (color_by and views are the loader's to validate: sim/scene.cpp); on_frame
// throws OutputError when a file cannot be written.
std::unique_ptr<RunObserver> make_output_observer(const Scene& scene,
                                                  const std::filesystem::path& out_dir);

// Throws InputError unless every frame a resume keeps (the first `frames` of each series the
// scene writes, as the checkpoint lists them) is in out_dir/frames/: the .pvd series would
// otherwise list files that are gone.
void check_frames_resumable(const Scene& scene, const std::filesystem::path& out_dir,
                            std::size_t frames);

// The analysis behind the plots, made at the final frame by an observer from
// make_output_observer (nullptr before the final frame, with plots off, or for another
// observer): reuse it, e.g. analysis::to_json(*a) for summary.json, rather than analysing the
// final state twice (analyze() takes seconds for a 4500-particle bed).
const analysis::Analysis* final_analysis(const RunObserver& output_observer);
// The same for the radical Voronoi cells of the final frame (voronoi::analyze; made at the final
// frame whatever the outputs; nullptr before it or for another observer).
const voronoi::Voronoi* final_voronoi(const RunObserver& output_observer);

// A vertical plane through the bed for the cut-away view: axis = fraction x the box length
// along x or y. The spheres whose centre lies in front of it (x > plane for an x cut, y < plane
// for a y cut: the side the iso camera looks from) are left out, and the camera faces the cut.
enum class CutAxis { X, Y };
struct CutPlane {
  CutAxis axis = CutAxis::X;
  double fraction = 0.5;  // in [0, 1]
};
// "x=0.5" (AXIS=FRACTION) -> CutPlane. Throws InputError naming `flag` and the text when the
// axis is not x or y, the fraction not a number or outside [0, 1].
CutPlane parse_cut(const std::string& text, const std::string& flag = "--cut");

// How the spheres are drawn (viz/render.hpp, RenderOptions::mapper). Imposter: one
// screen-facing triangle per sphere whose fragment shader ray-casts the true sphere
// (vtkOpenGLSphereMapper): exact outline, depth and normal at every pixel, a small fixed cost per
// sphere (and the hidden ones are left out). Glyph: a polygon sphere (vtkSphereSource) per
// particle (vtkGlyph3DMapper), the renderer of the builds before imposters: the same picture
// (bench/README.md), 6x slower for 1e5 spheres and 20x for 1e6, with 4-5x the memory.
enum class SphereMapper { Imposter, Glyph };
// "imposter" / "glyph" -> SphereMapper. Throws InputError naming `flag` and the text otherwise.
SphereMapper parse_sphere_mapper(const std::string& text, const std::string& flag = "--mapper");
// The camera zoom of `cohpack render --zoom`: a number in [kMinZoom, kMaxZoom]. Throws
// InputError naming `flag` and the text otherwise.
inline constexpr double kMinZoom = 0.1, kMaxZoom = 100;
double parse_zoom(const std::string& text, const std::string& flag = "--zoom");

// What `cohpack render` draws: the particles coloured by an array (the default), or the force
// network (`--network`, from the contacts_NNNNNN.vtp beside the frame); either of them cut away
// (`--cut`).
struct FrameView {
  bool network = false;
  std::optional<CutPlane> cut;
  bool ssao = true;  // ambient occlusion on the spheres (`--no-ssao`: off; viz/render.hpp)
  SphereMapper mapper = SphereMapper::Imposter;  // `--mapper`
  double zoom = 1;                               // `--zoom`: on the camera fitted to the box
};

// `cohpack render FRAME.vtp [--color-by ARRAY] [--camera iso|front|top] [--network]
// [--cut AXIS=FRACTION] [--no-ssao] [--mapper imposter|glyph] [--zoom F] [--size WxH] -o out.png`.
// Returns 0. Throws InputError naming the file (missing or unreadable .vtp, unknown array or
// camera, bad size or zoom, no contacts frame for --network) and OutputError naming out.png when
// it cannot be written.
int render_frame_command(const std::filesystem::path& frame, const std::string& color_by,
                         const std::string& camera, int width, int height,
                         const std::filesystem::path& out_png, const FrameView& view = {});

// A saved particle frame read back: the state (masses from `density`), the box and time from its
// field data, and the touching contacts from the contacts_NNNNNN.vtp beside it when present.
// Throws InputError naming the file when it is missing, damaged or not a cohpack frame.
struct Frame {
  State state;
  std::vector<ContactRecord> contacts;
  bool has_contacts = false;
  Box box;
  double time = 0;
};
Frame read_frame(const std::filesystem::path& particles_vtp, double density);

// "WxH" (e.g. "1200x900", 16..8192 each) -> {W, H}; throws InputError quoting the text.
std::pair<int, int> parse_image_size(const std::string& text);

}  // namespace cohpack::viz
