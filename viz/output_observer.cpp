// The run observer that writes a run's VTK series, renders and plots (see viz/viz.hpp).
#include <algorithm>
#include <cstdio>
#include <optional>
#include <utility>

#include <vtkPolyData.h>

#include "sim/analysis.hpp"
#include "sim/fileio.hpp"
#include "viz/paraview_script.hpp"
#include "viz/plots.hpp"
#include "viz/render.hpp"
#include "viz/viz.hpp"
#include "viz/vtk_output.hpp"
#include "voronoi/voronoi.hpp"

namespace cohpack::viz {

namespace {

std::string numbered(const char* stem, int frame) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s_%06d", stem, frame);
  return buf;
}

class OutputObserver : public RunObserver {
 public:
  OutputObserver(const Scene& scene, std::filesystem::path out)
      : cfg_(scene.output),
        run_name_(scene.run.name),
        out_(std::move(out)),
        particles_pvd_(out_ / "particles.pvd"),
        contacts_pvd_(out_ / "contacts.pvd") {
    // The camera views name the snapshots; Cut adds the cut-away view of the final state. The
    // loader guarantees at least one view.
    for (const View v : cfg_.views) {
      if (v == View::Cut)
        cut_view_ = true;
      else
        cameras_.push_back(to_string(v));
    }
    if (cameras_.empty()) cameras_ = {to_string(View::Iso)};
  }

  // The frames before the checkpoint stay in the series; later ones (and the frame written when
  // the run stopped) are overwritten as the resumed run reaches them again.
  void on_resume(const ResumePoint& r) override {
    started_ = true;
    std::vector<std::pair<double, std::string>> particles, contacts;
    for (std::size_t k = 0; k < r.frame_times.size(); ++k) {
      particles.emplace_back(r.frame_times[k], "frames/" + numbered("particles", int(k)) + ".vtp");
      contacts.emplace_back(r.frame_times[k], "frames/" + numbered("contacts", int(k)) + ".vtp");
    }
    if (cfg_.frames || cfg_.contacts) ensure_directory(out_ / "frames");
    if (cfg_.frames) particles_pvd_.reset(std::move(particles));
    if (cfg_.contacts) contacts_pvd_.reset(std::move(contacts));
    if (cfg_.snapshots) ensure_directory(out_ / "renders");
    if (cfg_.plots) ensure_directory(out_ / "plots");
  }

  void on_frame(const ObservedFrame& snap) override {
    const State& state = *snap.state;
    const std::vector<ContactRecord> no_contacts;
    const std::vector<ContactRecord>& contacts = snap.contacts ? *snap.contacts : no_contacts;
    const bool series = cfg_.frames || cfg_.contacts;
    if (!started_) start(snap, series);

    // The per-particle analysis: the whole of it at the final frame for the plots, else only
    // the coordination numbers (for the frame's coordination array).
    std::optional<analysis::Analysis>& full = final_;
    std::vector<int> coordination;
    const bool need_particles = cfg_.frames || cfg_.snapshots;
    if (snap.final && cfg_.plots) {
      full = analysis::analyze(
          state, &contacts, snap.box,
          snap.params ? analysis::run_analysis_options(*snap.params) : analysis::AnalysisOptions{});
      coordination = full->coordination;
    } else if (need_particles) {
      coordination =
          analysis::coordination_numbers(state, analysis::AnalysisOptions{}.critical_factor);
    }

    // The radical Voronoi cells: the local solid fraction of every particle frame, and at the
    // final frame the statistics for summary.json and the plot.
    std::optional<voronoi::Voronoi> cells;
    if (need_particles || snap.final) cells = voronoi::analyze(state, snap.box);

    vtkSmartPointer<vtkPolyData> particles;
    if (need_particles) {
      const analysis::ParticleStress stress =
          full ? full->stress : analysis::particle_stress(state, contacts);
      const analysis::Rattlers rattlers =
          full ? full->rattlers : analysis::find_rattlers(state, contacts);
      particles = particles_polydata(state, coordination, snap.time, snap.box, &stress,
                                     cells->local_solid_fraction, rattlers.rattler);
    }
    if (cfg_.frames) {
      const std::string rel = "frames/" + numbered("particles", snap.frame) + ".vtp";
      write_vtp(particles, out_ / rel, cfg_.vtk_encoding);
      particles_pvd_.add(snap.time, rel);
    }
    // The contact frame: written with contacts on, drawn as the force network at the end.
    const bool network = cfg_.snapshots && snap.final;
    vtkSmartPointer<vtkPolyData> contact_frame;
    if (cfg_.contacts || network) contact_frame = contacts_polydata(state, contacts, snap.time);
    if (cfg_.contacts) {
      const std::string rel = "frames/" + numbered("contacts", snap.frame) + ".vtp";
      write_vtp(contact_frame, out_ / rel, cfg_.vtk_encoding);
      contacts_pvd_.add(snap.time, rel);
    }

    if (cfg_.snapshots) {
      std::string stem;
      if (snap.frame == 0)
        stem = "initial";
      else if (snap.final)
        stem = "final";
      else if (cfg_.render_every > 0 && snap.frame % cfg_.render_every == 0)
        stem = numbered("frame", snap.frame);
      if (!stem.empty()) {
        RenderOptions o;
        o.color_by = cfg_.color_by;
        o.width = cfg_.image_width;
        o.height = cfg_.image_height;
        o.ssao = cfg_.ssao;
        for (std::size_t k = 0; k < cameras_.size(); ++k) {
          o.camera = cameras_[k];
          const std::string name = stem + (k == 0 ? "" : "_" + cameras_[k]) + ".png";
          render_particles(particles, snap.box, o, out_ / "renders" / name);
        }
      }
    }
    if (network) {
      RenderOptions o;
      o.width = cfg_.image_width;
      o.height = cfg_.image_height;
      o.camera = cameras_.front();
      render_force_network(particles, contact_frame, snap.box, o,
                           out_ / "renders" / "force_network.png");
      if (cut_view_) {
        o.color_by = cfg_.color_by;
        o.ssao = cfg_.ssao;
        o.cut = CutPlane{CutAxis::X, 0.5};
        render_particles(particles, snap.box, o, out_ / "renders" / "cut.png");
      }
    }

    if (snap.final) final_voronoi_ = std::move(cells);
    if (snap.final && full) {
      write_analysis_plots(*full, out_ / "plots");
      write_local_solid_fraction_plot(*final_voronoi_, out_ / "plots");
    }
  }

  const std::optional<analysis::Analysis>& final_analysis() const { return final_; }
  const std::optional<voronoi::Voronoi>& final_voronoi() const { return final_voronoi_; }

 private:
  void start(const ObservedFrame& snap, bool series) {
    started_ = true;
    ensure_directory(out_);
    if (series) {
      ensure_directory(out_ / "frames");
      write_vtp(box_polydata(snap.box), out_ / "box.vtp", cfg_.vtk_encoding);
      const double tube = 0.4 * snap.state->mean_radius();  // the largest force's tube
      if (cfg_.frames)
        write_file_atomic(
            out_ / "open_in_paraview.py",
            paraview_script(run_name_, cfg_.color_by, tube > 0 ? tube : 1e-6, cfg_.contacts));
    }
    if (cfg_.snapshots) ensure_directory(out_ / "renders");
    if (cfg_.plots) ensure_directory(out_ / "plots");
  }

  OutputConfig cfg_;
  std::vector<std::string> cameras_;  // the camera presets of cfg_.views, in order
  bool cut_view_ = false;             // cfg_.views holds "cut"
  std::optional<analysis::Analysis> final_;
  std::optional<voronoi::Voronoi> final_voronoi_;
  std::string run_name_;
  std::filesystem::path out_;
  PvdSeries particles_pvd_, contacts_pvd_;
  bool started_ = false;
};

}  // namespace

const analysis::Analysis* final_analysis(const RunObserver& observer) {
  const auto* o = dynamic_cast<const OutputObserver*>(&observer);
  return o && o->final_analysis() ? &*o->final_analysis() : nullptr;
}

const voronoi::Voronoi* final_voronoi(const RunObserver& observer) {
  const auto* o = dynamic_cast<const OutputObserver*>(&observer);
  return o && o->final_voronoi() ? &*o->final_voronoi() : nullptr;
}

void check_frames_resumable(const Scene& scene, const std::filesystem::path& out_dir,
                            std::size_t frames) {
  for (const auto& [stem, on] : {std::pair<const char*, bool>{"particles", scene.output.frames},
                                 std::pair<const char*, bool>{"contacts", scene.output.contacts}}) {
    if (!on) continue;
    for (std::size_t k = 0; k < frames; ++k) {
      const std::filesystem::path f = out_dir / "frames" / (numbered(stem, int(k)) + ".vtp");
      std::error_code ec;
      if (!std::filesystem::is_regular_file(f, ec))
        throw InputError(f.string() + ": missing; the checkpoint lists " + std::to_string(frames) +
                         " frames written before it, which the resumed series keeps: the folder "
                         "was changed since the run stopped (restore frames/, or start the run "
                         "anew)");
    }
  }
}

std::unique_ptr<RunObserver> make_output_observer(const Scene& scene,
                                                  const std::filesystem::path& out_dir) {
  return std::make_unique<OutputObserver>(scene, out_dir);
}

}  // namespace cohpack::viz
