#pragma once
// The entry points of viz/ for app/ (no VTK headers needed to include this one).
#include <filesystem>
#include <memory>
#include <string>
#include <utility>

#include "sim/analysis.hpp"
#include "sim/run.hpp"
#include "sim/scene.hpp"

namespace cohpack::viz {

// The run's outputs under out_dir, frame by frame (README.md lists them):
//   frames/particles_NNNNNN.vtp + particles.pvd   ([output] frames)
//   frames/contacts_NNNNNN.vtp  + contacts.pvd    ([output] contacts)
//   box.vtp (with frames or contacts), open_in_paraview.py (with frames)
//   renders/initial.png, renders/final.png, renders/frame_NNNNNN.png every render_every-th
//   frame; the first of [output] views under those names, the others as ..._<view>.png
//                                                 ([output] snapshots, color_by, image size)
//   plots/{rdf,force_distribution,coordination}.{png,csv} at the final frame  ([output] plots)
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

// `cohpack render FRAME.vtp [--color-by ARRAY] [--camera iso|front|top] [--size WxH] -o out.png`.
// Returns 0. Throws InputError naming the file (missing or unreadable .vtp, unknown array or
// camera, bad size) and OutputError naming out.png when it cannot be written.
int render_frame_command(const std::filesystem::path& frame, const std::string& color_by,
                         const std::string& camera, int width, int height,
                         const std::filesystem::path& out_png);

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
