#pragma once
// `cohpack report`: a campaign's finished runs against the paper (Tayeb et al.).
//
//   collect()            scene files -> one Case per (model, cohesion, distribution, radius), its
//                        run folder's summary.json and analysis CSVs, the paper's values, and
//                        the cohesive-force-to-weight ratios of `cohpack check` (check_scene)
//   write_results_csv()  REPORT_DIR/results.csv, one row per case
//   figure_plans()       what each figure shows (data only; viz/report_figures renders them)
//   discussion()         the trends of the paper tested on our data and on the paper's own
//   markdown()           REPORT_DIR/REPORT.md
//
// Cases are matched by the scene's parameters, never by file or run names: a scaled-down
// campaign with other names (or suffixes) lines up with the paper's tables as long as its scenes
// say the same model, cohesion, distribution and mean radius. Missing and unfinished runs are
// listed and left out of the comparisons; everything else is still reported.
#include <array>
#include <compare>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sim/scene.hpp"

namespace cohpack::report {

// ---------------------------------------------------------------------------------------------
// Cases and the paper's numbers
// ---------------------------------------------------------------------------------------------

// What identifies one of the paper's 60 scenarios.
struct CaseKey {
  NormalModel model = NormalModel::Hertz;
  bool cohesion = false;  // SJKR (and, for Hertz, van der Waals) on
  Distribution distribution = Distribution::Mono;
  int radius_um = 0;  // mean radius rounded to a whole micrometre
  auto operator<=>(const CaseKey&) const = default;
};
// model, cohesion (SJKR or van der Waals on), distribution and the mean radius of a scene.
CaseKey case_key(const Scene& scene);
// "hertz-coh-mono-R075" (the paper scene names of scripts/make-paper-scenes.sh).
std::string case_name(const CaseKey& key);

enum class Quantity { Porosity, Coordination, MeanNetForce };
const char* to_string(Quantity q);  // "porosity", "coordination", "mean_net_force" (CSV names)

struct PaperValue {
  double value = 0;  // SI: porosity and coordination [-], mean net force [N]
  int table = 0;     // the paper's table number (2-7)
  std::string note;  // a remark on a doubtful printed value (from the CSV), or empty
};
struct PaperCase {
  std::optional<PaperValue> porosity, coordination, net_force;
};
struct PaperTables {
  std::map<CaseKey, PaperCase> cases;
  std::string source;  // where they were read from
};
// The CSV format of data/paper/paper-tables.csv (see data/paper/README.md): '#' comments, the
// header table,model,cohesion,distribution,radius_um,quantity,value,unit,note, one number a
// row. Throws InputError naming source:line, the column, the value and what was expected.
PaperTables parse_paper_tables(const std::string& csv_text, const std::string& source);
PaperTables load_paper_tables(const std::filesystem::path& csv);
// data/paper/paper-tables.csv as built into the program.
const char* builtin_paper_tables_csv();
PaperTables builtin_paper_tables();

// ---------------------------------------------------------------------------------------------
// Runs
// ---------------------------------------------------------------------------------------------

enum class CaseStatus {
  Settled,      // finished: the mean speed fell below settle_speed
  ReachedTEnd,  // finished at t_end without settling
  Interrupted,  // stopped by a signal (a resumable or abandoned run)
  Failed,       // stopped on a numerical failure
  Incomplete,   // no summary.json of the folder's current run yet (running, or killed)
  Missing,      // no run folder
  Foreign,      // the folder holds another run (other run.name or other parameters)
  NoScene,      // a paper case with no scene in the campaign
};
const char* to_string(CaseStatus s);
bool finished(CaseStatus s);  // Settled or ReachedTEnd: the values are compared with the paper

// g(r) and the net-force histogram read back from a run's analysis/ CSVs.
struct Curve {
  std::vector<double> x, y;
  bool empty() const { return x.empty(); }
};

// The quantities past the paper (cohpack's own analysis, not in Tayeb et al.) the report shows
// per case: read from summary.json by `key`, written to results.csv as `column` and to REPORT.md's
// "Beyond the paper" table under `title`, all from this one list.
struct BeyondPaperQuantity {
  const char* column;
  const char* key;  // in summary.json
  const char* title;
  int digits;  // significant digits in REPORT.md
};
inline constexpr BeyondPaperQuantity kBeyondPaper[] = {
    {"local_solid_fraction", "analysis.voronoi.mean", "local solid fraction (Voronoi), mean", 4},
    {"local_solid_fraction_std", "analysis.voronoi.std", "its std", 3},
    {"rattler_fraction", "analysis.coordination.rattler_fraction", "rattler fraction", 3},
    {"coordination_without_rattlers", "analysis.coordination.mean_without_rattlers",
     "coordination without rattlers", 4},
    {"fabric_anisotropy", "analysis.fabric.anisotropy", "fabric anisotropy", 3},
    {"strong_fraction_contacts", "analysis.contact_force.strong_fraction_contacts",
     "strong contacts (fraction)", 3},
    {"strong_fraction_load", "analysis.contact_force.strong_fraction_load",
     "load on strong contacts (fraction)", 3},
    {"mean_pressure_Pa", "analysis.stress.mean_pressure", "mean pressure [Pa]", 3},
    {"janssen_k", "analysis.stress.profile.janssen_k", "Janssen K", 3},
    {"floor_load_over_weight", "analysis.walls.floor_load_over_weight", "floor load / weight", 3},
    {"force_balance_relative", "analysis.force_balance.relative", "force balance residual / weight",
     3},
};
inline constexpr std::size_t kBeyondPaperCount = std::size(kBeyondPaper);

// What a run folder says about its run (summary.json and analysis/*.csv).
struct RunData {
  std::string stop_reason, stop_message;
  std::int64_t steps = 0;
  double sim_time = 0;  // simulated time at the end of the run [s]
  double wall_seconds = 0;
  double particle_steps_per_second = 0;
  int threads = 1;
  int segments = 1;  // 1 + the number of resumes from a checkpoint
  std::size_t particles = 0;
  double radius_mean = 0, radius_std = 0;  // realised [m]
  double density = 0;                      // [kg/m^3]
  double gravity = 9.81;                   // |g| [m/s^2]
  std::optional<double> porosity_bulk, porosity_core;
  std::optional<double> bed_height;  // mean column height of the bed [m]
  std::optional<double> coordination_mean, coordination_core;
  std::optional<double> net_force_mean;          // mean |F_i|, every force but gravity [N]
  std::optional<double> pair_normal_force_mean;  // mean pair normal force [N]
  std::array<std::optional<double>, kBeyondPaperCount> beyond_paper;  // as kBeyondPaper
  Curve rdf;            // x = r / mean diameter, y = g(r)   (analysis/rdf.csv)
  Curve net_force_pdf;  // x = |F| [N], y = density [1/N]    (analysis/net_contact_force.csv)
  std::vector<std::string> notes;  // e.g. a missing CSV, run-time overrides of the scene
  double weight() const;           // m g of a particle of the mean radius [N]
};

// Cohesive force against weight for the scene's mean radius, from check_scene (`cohpack check`).
struct CohesionRatios {
  double mean_radius = 0;                      // [m]
  double weight = 0;                           // [N]
  std::optional<double> sjkr_over_weight;      // SJKR force at the resting overlap / weight
  std::optional<double> vdw_over_weight;       // van der Waals force at h_min / weight
  std::optional<double> vdw_jump_over_weight;  // van der Waals force at its cut-off gap / weight
};

struct Case {
  CaseKey key;
  std::string name;  // case_name(key)
  std::optional<std::filesystem::path> scene_file;
  std::string run_name;  // run.name of the scene
  std::filesystem::path run_dir;
  CaseStatus status = CaseStatus::NoScene;
  std::string status_detail;   // why, in words
  std::optional<RunData> run;  // when summary.json was read (finished or not)
  std::optional<Scene> scene;  // the loaded scene
  std::optional<CohesionRatios> cohesion_ratios;
  PaperCase paper;
  bool in_paper = false;  // the paper has values for this key
  bool done() const { return finished(status) && run.has_value(); }
};

struct Campaign {
  std::vector<Case> cases;  // ordered by model, cohesion (on first), distribution, radius
  std::vector<std::filesystem::path> scene_inputs;  // as given
  std::filesystem::path runs_root;                  // --runs, or empty: each scene's output_dir
  std::string paper_source;
  std::size_t count(CaseStatus s) const;
  std::size_t finished_count() const;
  bool complete() const;  // every case finished, none without a scene
  const Case* find(const CaseKey& key) const;
};

// Scene inputs: folders (every *.toml directly inside) and .toml files. runs_root: the run of a
// scene is runs_root/<run.name>; empty: output_dir(scene, "") (out/<run.name> by default).
// Throws SceneError (a bad scene), InputError (no scenes, a duplicate case, a malformed
// summary.json or CSV: naming the file, key, value and what was expected).
Campaign collect(const std::vector<std::filesystem::path>& scene_inputs,
                 const std::filesystem::path& runs_root, const PaperTables& paper);

// REPORT_DIR/results.csv: one row per case (the columns are listed in its header).
void write_results_csv(const Campaign& c, const std::filesystem::path& file);

// ---------------------------------------------------------------------------------------------
// Figures (data only; rendered by viz/report_figures)
// ---------------------------------------------------------------------------------------------

enum class FigureKind { Porosity, Coordination, Rdf, ForceDistribution };

struct FigureSeries {
  std::string label;
  std::vector<double> x, y;
  int color = 0;        // index into a palette (the same index, the same colour)
  bool dashed = false;  // the paper's values
  bool markers = true;
};

struct FigurePlan {
  FigureKind kind = FigureKind::Porosity;
  std::string file;  // relative to the report folder, e.g. figures/porosity-hertz-coh.png
  std::string title, note, x_title, y_title, caption;
  std::vector<FigureSeries> series;
  bool y_from_zero = true;
  bool x_from_zero = true;
  std::optional<std::pair<double, double>> x_range;  // a fixed x range
  bool legend_bottom = false;                        // the legend in the lower right corner
  // which panel it is (for the layout in REPORT.md)
  NormalModel model = NormalModel::Hertz;
  bool cohesion = false;
  int radius_um = 0;
  Distribution distribution = Distribution::Mono;
};

// Figures 5-6 (porosity and coordination against radius: per model and cohesion, every
// distribution, ours and the paper's), 7-11 (g(r) per radius, model and cohesion, one curve per
// distribution), 12-14 (net-force distributions per radius and distribution, one curve per
// model and cohesion). A figure with no data at all is left out (REPORT.md says so).
std::vector<FigurePlan> figure_plans(const Campaign& c);

// ---------------------------------------------------------------------------------------------
// Discussion and REPORT.md
// ---------------------------------------------------------------------------------------------

// A claim of the paper tested on our finished cases and on the paper's own tables.
struct TrendCheck {
  std::string claim;
  int ours_holds = 0, ours_of = 0;    // comparisons in our data that agree / made
  int paper_holds = 0, paper_of = 0;  // the same on the paper's numbers
  std::string detail;                 // numbers behind it, in words
};
enum class Verdict { Holds, Partly, DoesNotHold, NoData };
Verdict verdict(int holds, int of);  // >= 80%: holds, >= 50%: partly
const char* to_string(Verdict v);

// Thresholds of "alike" in the discussion.
inline constexpr double kPorosityAlike = 0.02;      // absolute difference in porosity
inline constexpr double kCoordinationAlike = 0.05;  // relative difference in coordination
inline constexpr double kForceAlike = 0.10;         // relative difference in mean net force

std::vector<TrendCheck> trend_checks(const Campaign& c);
// The generated discussion (markdown): the trends, the cohesion-to-weight ratios, and where and
// why our numbers differ from the paper's.
std::string discussion(const Campaign& c);

// REPORT.md; `figures`: the plans that were rendered (paths relative to the report folder).
std::string markdown(const Campaign& c, const std::vector<FigurePlan>& figures);

}  // namespace cohpack::report
