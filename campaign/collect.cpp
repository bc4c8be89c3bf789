// `cohpack report`, collecting a campaign: cases from the scenes, the paper's tables, and what
// each run folder (summary.json, analysis/*.csv) says about its run.
#include "campaign/report.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <numbers>
#include <set>
#include <sstream>

#include <toml++/toml.h>
#include <nlohmann/json.hpp>

#include "sim/check.hpp"
#include "sim/fileio.hpp"
#include "sim/insertion.hpp"
#include "sim/material.hpp"
#include "sim/rng.hpp"
#include "sim/run.hpp"
#include "sim/run_folder.hpp"
#include "sim/text.hpp"

#include "campaign/report_util.hpp"

namespace cohpack::report {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace detail;

// ---------------------------------------------------------------------------------------------
// Cases and the paper's numbers
// ---------------------------------------------------------------------------------------------

CaseKey case_key(const Scene& scene) {
  CaseKey k;
  k.model = scene.contact.model;
  k.cohesion = scene.contact.cohesion == Cohesion::Sjkr || scene.contact.van_der_waals;
  k.distribution = scene.particles.distribution;
  k.radius_um = int(std::lround(scene.particles.radius * 1e6));
  return k;
}

std::string case_name(const CaseKey& k) {
  char r[16];
  std::snprintf(r, sizeof r, "R%03d", k.radius_um);
  return std::string(to_string(k.model)) + "-" + cohesion_tag(k.cohesion) + "-" +
         to_string(k.distribution) + "-" + r;
}

const char* to_string(Quantity q) {
  switch (q) {
    case Quantity::Porosity:
      return "porosity";
    case Quantity::Coordination:
      return "coordination";
    case Quantity::MeanNetForce:
      return "mean_net_force";
  }
  return "?";
}

PaperTables parse_paper_tables(const std::string& text, const std::string& source) {
  static const std::string kHeader =
      "table,model,cohesion,distribution,radius_um,quantity,value,unit,note";
  static const char* kColumns[] = {"table",    "model", "cohesion", "distribution", "radius_um",
                                   "quantity", "value", "unit",     "note"};
  PaperTables out;
  out.source = source;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  const auto fail = [&](int col, const std::string& value, const std::string& expected) {
    throw InputError(source + ":" + std::to_string(line_no) + ": " + kColumns[col] + " = '" +
                     value + "': expected " + expected);
  };
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (!header_seen) {
      if (t != kHeader)
        throw InputError(source + ":" + std::to_string(line_no) + ": header '" + t +
                         "': expected '" + kHeader + "'");
      header_seen = true;
      continue;
    }
    const std::vector<std::string> f = split_csv(t, 9);
    if (f.size() < 8)
      throw InputError(source + ":" + std::to_string(line_no) + ": " + std::to_string(f.size()) +
                       " columns: expected 8 or 9 (" + kHeader + ")");
    double table_d = 0;
    if (!parse_double(f[0], table_d) || table_d != std::floor(table_d) || table_d < 2 ||
        table_d > 7)
      fail(0, f[0], "a table number 2-7");
    const int table = int(table_d);
    CaseKey key;
    if (f[1] == "hertz")
      key.model = NormalModel::Hertz;
    else if (f[1] == "hooke")
      key.model = NormalModel::Hooke;
    else
      fail(1, f[1], "hertz or hooke");
    if (f[2] == "coh")
      key.cohesion = true;
    else if (f[2] == "nocoh")
      key.cohesion = false;
    else
      fail(2, f[2], "coh or nocoh");
    if (f[3] == "mono")
      key.distribution = Distribution::Mono;
    else if (f[3] == "uniform")
      key.distribution = Distribution::Uniform;
    else if (f[3] == "gaussian")
      key.distribution = Distribution::Gaussian;
    else
      fail(3, f[3], "mono, uniform or gaussian");
    double r = 0;
    if (!parse_double(f[4], r) || r != std::floor(r) || r <= 0 || r > 1e6)
      fail(4, f[4], "a mean radius in whole micrometres");
    key.radius_um = int(r);
    Quantity q;
    if (f[5] == "porosity")
      q = Quantity::Porosity;
    else if (f[5] == "coordination")
      q = Quantity::Coordination;
    else if (f[5] == "mean_net_force")
      q = Quantity::MeanNetForce;
    else
      fail(5, f[5], "porosity, coordination or mean_net_force");
    double v = 0;
    if (!parse_double(f[6], v)) fail(6, f[6], "a number");
    if (q == Quantity::Porosity && !(v > 0 && v < 1)) fail(6, f[6], "a porosity in (0, 1)");
    if (q == Quantity::Coordination && !(v >= 0 && v <= 20))
      fail(6, f[6], "a coordination number in [0, 20]");
    if (q == Quantity::MeanNetForce && !(v > 0)) fail(6, f[6], "a force > 0 in N");
    const char* unit = q == Quantity::MeanNetForce ? "N" : "-";
    if (f[7] != unit) fail(7, f[7], std::string("'") + unit + "' for " + to_string(q));
    if (paper_table(key.model, key.cohesion, q) != table)
      fail(0, f[0],
           "table " + std::to_string(paper_table(key.model, key.cohesion, q)) + " for " +
               to_string(q) + " of " + to_string(key.model) + " " + cohesion_tag(key.cohesion));
    PaperCase& pc = out.cases[key];
    std::optional<PaperValue>& slot = q == Quantity::Porosity       ? pc.porosity
                                      : q == Quantity::Coordination ? pc.coordination
                                                                    : pc.net_force;
    if (slot)
      throw InputError(source + ":" + std::to_string(line_no) + ": " + to_string(q) + " of " +
                       case_name(key) + " given twice");
    slot = PaperValue{v, table, f.size() > 8 ? f[8] : std::string()};
  }
  if (!header_seen) throw InputError(source + ": no header line: expected '" + kHeader + "'");
  return out;
}

PaperTables load_paper_tables(const fs::path& csv) {
  if (!fs::is_regular_file(csv)) throw InputError(csv.string() + ": no such paper-tables file");
  return parse_paper_tables(read_text(csv), csv.string());
}

PaperTables builtin_paper_tables() {
  return parse_paper_tables(builtin_paper_tables_csv(),
                            "data/paper/paper-tables.csv (built into cohpack)");
}

// ---------------------------------------------------------------------------------------------
// Runs
// ---------------------------------------------------------------------------------------------

const char* to_string(CaseStatus s) {
  switch (s) {
    case CaseStatus::Settled:
      return "settled";
    case CaseStatus::ReachedTEnd:
      return "t_end";
    case CaseStatus::Interrupted:
      return "interrupted";
    case CaseStatus::Failed:
      return "failed";
    case CaseStatus::Incomplete:
      return "incomplete";
    case CaseStatus::Missing:
      return "missing";
    case CaseStatus::Foreign:
      return "foreign";
    case CaseStatus::NoScene:
      return "no_scene";
  }
  return "?";
}

bool finished(CaseStatus s) {
  return s == CaseStatus::Settled || s == CaseStatus::ReachedTEnd;
}

double RunData::weight() const {
  return sphere_mass(density, radius_mean) * gravity;
}

std::size_t Campaign::count(CaseStatus s) const {
  return std::size_t(
      std::count_if(cases.begin(), cases.end(), [&](const Case& c) { return c.status == s; }));
}
std::size_t Campaign::finished_count() const {
  return std::size_t(
      std::count_if(cases.begin(), cases.end(), [](const Case& c) { return c.done(); }));
}
bool Campaign::complete() const {
  return finished_count() == cases.size();
}
const Case* Campaign::find(const CaseKey& key) const {
  for (const Case& c : cases)
    if (c.key == key) return &c;
  return nullptr;
}

namespace {

// summary.json, read with messages that name the file, the key, the value and the expectation.
class SummaryFile {
 public:
  explicit SummaryFile(fs::path file) : file_(std::move(file)) {
    try {
      root_ = json::parse(read_text(file_));
    } catch (const json::exception& e) {
      throw InputError(file_.string() + ": not valid JSON (" + e.what() + ")");
    }
    if (!root_.is_object()) throw InputError(file_.string() + ": expected a JSON object");
  }

  // nullptr when a key on the way is missing.
  const json* find(const std::string& dotted) const {
    const json* j = &root_;
    std::size_t start = 0;
    while (start <= dotted.size()) {
      const auto dot = dotted.find('.', start);
      const std::string part =
          dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      if (!j->is_object()) return nullptr;
      const auto it = j->find(part);
      if (it == j->end()) return nullptr;
      j = &*it;
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    return j;
  }
  [[noreturn]] void fail(const std::string& key, const json& v, const std::string& what) const {
    throw InputError(file_.string() + ": " + key + " = " + v.dump() + ": expected " + what);
  }
  // A number, or nullopt when missing or null.
  std::optional<double> number(const std::string& key) const {
    const json* j = find(key);
    if (!j || j->is_null()) return std::nullopt;
    if (!j->is_number()) fail(key, *j, "a number (or null)");
    const double v = j->get<double>();
    if (!std::isfinite(v)) fail(key, *j, "a finite number");
    return v;
  }
  std::optional<std::string> string(const std::string& key) const {
    const json* j = find(key);
    if (!j || j->is_null()) return std::nullopt;
    if (!j->is_string()) fail(key, *j, "a string");
    return j->get<std::string>();
  }
  std::string required_string(const std::string& key) const {
    const auto s = string(key);
    if (!s) throw InputError(file_.string() + ": missing key " + key + " (a string)");
    return *s;
  }
  const json& root() const { return root_; }
  const fs::path& file() const { return file_; }

 private:
  fs::path file_;
  json root_;
};

// Columns of a numeric CSV with a header (analysis/*.csv of a run).
struct NumericCsv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> columns;
};
NumericCsv read_numeric_csv(const fs::path& file) {
  std::istringstream in(read_text(file));
  NumericCsv t;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    std::vector<std::string> cells = split_csv(line);
    if (t.header.empty()) {
      t.header = cells;
      t.columns.resize(cells.size());
      continue;
    }
    if (cells.size() != t.header.size())
      throw InputError(file.string() + ":" + std::to_string(line_no) + ": " +
                       std::to_string(cells.size()) + " columns: expected " +
                       std::to_string(t.header.size()) + " as in the header");
    for (std::size_t k = 0; k < cells.size(); ++k) {
      double v = 0;
      if (!parse_double(cells[k], v))
        throw InputError(file.string() + ":" + std::to_string(line_no) + ": " + t.header[k] +
                         " = '" + cells[k] + "': expected a number");
      t.columns[k].push_back(v);
    }
  }
  if (t.header.empty()) throw InputError(file.string() + ": empty: expected a CSV with a header");
  return t;
}
const std::vector<double>& column(const NumericCsv& t, const fs::path& file,
                                  const std::string& name) {
  for (std::size_t k = 0; k < t.header.size(); ++k)
    if (t.header[k] == name) return t.columns[k];
  std::string have;
  for (const std::string& h : t.header) have += (have.empty() ? "" : ",") + h;
  throw InputError(file.string() + ": no column '" + name + "' (has " + have + ")");
}
Curve read_curve(const fs::path& file, const std::string& x, const std::string& y) {
  const NumericCsv t = read_numeric_csv(file);
  return {column(t, file, x), column(t, file, y)};
}

// The scene as summary.json's `inputs` holds it (run_summary: toml++ -> JSON).
json scene_json(const Scene& scene) {
  std::ostringstream js;
  js << toml::json_formatter{toml::parse(scene.resolved_toml)};
  return json::parse(js.str());
}

bool same_value(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return x == y || std::abs(x - y) <= 1e-12 * std::max(std::abs(x), std::abs(y));
  }
  if (a.is_array() && b.is_array()) {
    if (a.size() != b.size()) return false;
    for (std::size_t k = 0; k < a.size(); ++k)
      if (!same_value(a[k], b[k])) return false;
    return true;
  }
  return a == b;
}

// Where the run's inputs differ from the scene: "section.key = run value (scene: value)". Keys
// the run does not record (a scene key added since) are not compared.
std::vector<std::pair<std::string, std::string>> input_differences(const json& scene,
                                                                   const json& run) {
  static const std::set<std::string> kIgnored = {"run.name", "run.threads", "output"};
  std::vector<std::pair<std::string, std::string>> out;
  if (!run.is_object()) return out;
  for (const char* section :
       {"run", "box", "particles", "material", "contact", "walls", "gravity"}) {
    const json empty = json::object();
    const json& a = scene.contains(section) ? scene[section] : empty;
    const json& b = run.contains(section) && run[section].is_object() ? run[section] : empty;
    for (auto it = b.begin(); it != b.end(); ++it) {
      const std::string& k = it.key();
      const std::string full = std::string(section) + "." + k;
      if (kIgnored.count(full)) continue;
      const json va = a.contains(k) ? a[k] : json(nullptr);
      const json vb = b.contains(k) ? b[k] : json(nullptr);
      if (!same_value(va, vb))
        out.emplace_back(full,
                         vb.dump() + " (scene: " + (va.is_null() ? "unset" : va.dump()) + ")");
    }
  }
  return out;
}

// Keys whose difference makes the run another case (or another campaign's run).
bool identity_key(const std::string& key) {
  static const std::set<std::string> kIdentity = {"contact.model",
                                                  "contact.cohesion",
                                                  "contact.van_der_waals",
                                                  "particles.distribution",
                                                  "particles.radius",
                                                  "particles.count",
                                                  "box.lx",
                                                  "box.ly",
                                                  "particles.initial_state"};
  return kIdentity.count(key) > 0;
}

// Fill c.status, c.status_detail and c.run from the run folder.
void read_run(Case& c) {
  const fs::path& dir = c.run_dir;
  if (!fs::is_directory(dir)) {
    c.status = CaseStatus::Missing;
    c.status_detail = "no run folder " + dir.string();
    return;
  }
  const fs::path summary_file = dir / "summary.json";
  if (!fs::is_regular_file(summary_file)) {
    c.status = CaseStatus::Incomplete;
    c.status_detail = dir.string() +
                      " has no summary.json (still running, or stopped before "
                      "writing it)";
    if (fs::exists(dir / "checkpoint.bin")) c.status_detail += "; it holds a checkpoint";
    return;
  }
  // A run started in the folder since (another run id in scene.toml) has not finished yet, and
  // the folder's frames and series are already partly its own.
  if (const FolderState folder = read_folder_state(dir);
      folder.stop_reason && !folder.summary_is_current()) {
    c.status = CaseStatus::Incomplete;
    c.status_detail = summary_file.string() + " is of an earlier run (run id " +
                      folder.summary_run_id.value_or("none") + "); the run in " +
                      (dir / "scene.toml").string() + " (run id " +
                      folder.scene_run_id.value_or("none") + ") has not finished";
    return;
  }
  const SummaryFile s(summary_file);
  const std::string name = s.required_string("inputs.run.name");
  if (name != c.run_name) {
    c.status = CaseStatus::Foreign;
    c.status_detail = summary_file.string() + " is of run '" + name + "', not '" + c.run_name + "'";
    return;
  }
  RunData rd;
  const json* inputs = s.find("inputs");
  for (const auto& [key, what] :
       input_differences(scene_json(*c.scene), inputs ? *inputs : json())) {
    if (identity_key(key)) {
      c.status = CaseStatus::Foreign;
      c.status_detail = summary_file.string() + " was made with " + key + " = " + what +
                        ": another case or campaign uses this folder";
      return;
    }
    rd.notes.push_back("run made with " + key + " = " + what);
  }

  rd.stop_reason = s.required_string("run.stop_reason");
  rd.stop_message = s.string("run.stop_message").value_or("");
  rd.steps = std::int64_t(s.number("run.steps").value_or(0));
  rd.sim_time = s.number("run.time").value_or(0);
  rd.wall_seconds = s.number("run.wall_seconds").value_or(0);
  rd.particle_steps_per_second = s.number("run.particle_steps_per_second").value_or(0);
  rd.threads = int(s.number("run.threads").value_or(1));
  rd.segments = int(s.number("run.segments").value_or(1));
  rd.particles = std::size_t(s.number("bed.particles").value_or(0));
  rd.radius_mean = s.number("bed.radius_mean").value_or(c.scene->particles.radius);
  rd.radius_std = s.number("bed.radius_std").value_or(0);
  rd.density = s.number("inputs.material.density").value_or(c.scene->material.density);
  rd.gravity = c.scene->gravity.norm();
  if (const json* g = s.find("inputs.gravity.g"); g && g->is_array() && g->size() == 3) {
    double sum = 0;
    for (const json& v : *g) {
      if (!v.is_number()) s.fail("inputs.gravity.g", *g, "three numbers");
      sum += v.get<double>() * v.get<double>();
    }
    rd.gravity = std::sqrt(sum);
  }
  rd.porosity_bulk = s.number("analysis.porosity.bulk");
  rd.porosity_core = s.number("analysis.porosity.core");
  rd.bed_height = s.number("analysis.porosity.bed_height");
  rd.coordination_mean = s.number("analysis.coordination.mean");
  rd.coordination_core = s.number("analysis.coordination.mean_core");
  rd.net_force_mean = s.number("analysis.net_contact_force.mean_magnitude");
  rd.pair_normal_force_mean = s.number("analysis.contact_force.mean_normal");
  for (std::size_t k = 0; k < kBeyondPaperCount; ++k)
    rd.beyond_paper[k] = s.number(kBeyondPaper[k].key);
  if (!s.find("analysis")) rd.notes.push_back("summary.json has no analysis block");

  const fs::path rdf = dir / "analysis" / "rdf.csv";
  if (fs::is_regular_file(rdf))
    rd.rdf = read_curve(rdf, "r_over_d", "g");
  else
    rd.notes.push_back("no " + rdf.string());
  const fs::path force = dir / "analysis" / "net_contact_force.csv";
  if (fs::is_regular_file(force))
    rd.net_force_pdf = read_curve(force, "net_force_N_centre", "density");
  else
    rd.notes.push_back("no " + force.string());

  if (rd.stop_reason == to_string(StopReason::Settled)) {
    c.status = CaseStatus::Settled;
  } else if (rd.stop_reason == to_string(StopReason::TEnd)) {
    c.status = CaseStatus::ReachedTEnd;
  } else if (rd.stop_reason == to_string(StopReason::Interrupted)) {
    c.status = CaseStatus::Interrupted;
  } else if (rd.stop_reason == to_string(StopReason::Failed)) {
    c.status = CaseStatus::Failed;
  } else {
    c.status = CaseStatus::Incomplete;
    c.status_detail = "stop_reason '" + rd.stop_reason + "' in " + summary_file.string();
  }
  if (c.status_detail.empty()) c.status_detail = rd.stop_message;
  c.run = std::move(rd);
}

// The derived quantities `cohpack check` prints for the scene's bed (the radii as the run would
// draw them, or from its initial_state), reduced to cohesion against weight.
CohesionRatios cohesion_ratios(const Scene& scene) {
  std::vector<double> radii;
  double lz = 0;
  if (scene.particles.initial_state) {
    const InitialBed bed = make_initial_bed(scene);
    radii = bed.state.R;
    lz = bed.box.lz;
  } else {
    Rng rng(scene.run.seed);
    radii = draw_radii(scene.particles, rng);
    lz = scene.box.lz ? *scene.box.lz
                      : box_height_for_porosity(radii, scene.box.lx, scene.box.ly,
                                                *scene.box.initial_porosity);
  }
  const RadiusStats st = radius_stats(radii);
  const CheckReport rep = check_scene(scene, lz, st.mean, st.min, st.max, radii.size());
  const SceneNumbers& n = rep.numbers;
  CohesionRatios r;
  r.mean_radius = st.mean;
  r.weight = n.weight;
  const auto over_weight = [&](std::optional<double> F) -> std::optional<double> {
    if (!F) return std::nullopt;
    return *F / n.weight;
  };
  r.sjkr_over_weight = over_weight(n.sjkr_force);
  r.vdw_over_weight = over_weight(n.vdw_force);
  r.vdw_jump_over_weight = over_weight(n.vdw_jump);
  return r;
}

}  // namespace

Campaign collect(const std::vector<fs::path>& scene_inputs, const fs::path& runs_root,
                 const PaperTables& paper) {
  Campaign camp;
  camp.scene_inputs = scene_inputs;
  camp.runs_root = runs_root;
  camp.paper_source = paper.source;
  if (!runs_root.empty() && !fs::is_directory(runs_root))
    throw InputError("--runs " + runs_root.string() + ": no such folder");
  std::map<CaseKey, Case> cases;
  for (const fs::path& file : scene_files(scene_inputs)) {
    Scene scene = load_scene(file);
    Case c;
    c.scene_file = file;
    c.run_name = scene.run.name;
    c.run_dir = runs_root.empty() ? output_dir(scene, "") : runs_root / scene.run.name;
    c.cohesion_ratios = cohesion_ratios(scene);
    c.key = case_key(scene);
    if (c.key.radius_um == 0)  // an initial_state scene without particles.radius
      c.key.radius_um = int(std::lround(c.cohesion_ratios->mean_radius * 1e6));
    c.name = case_name(c.key);
    if (const auto it = cases.find(c.key); it != cases.end())
      throw InputError(file.string() + " and " + it->second.scene_file->string() +
                       " are the same case (" + c.name +
                       ": model, cohesion, distribution and mean radius): expected one scene " +
                       "per case");
    c.scene = std::move(scene);
    read_run(c);
    cases.emplace(c.key, std::move(c));
  }
  for (const auto& [key, pc] : paper.cases)
    if (!cases.count(key)) {
      Case c;
      c.key = key;
      c.name = case_name(key);
      c.status = CaseStatus::NoScene;
      c.status_detail = "no scene of this case in the campaign";
      cases.emplace(key, std::move(c));
    }
  for (auto& [key, c] : cases) {
    if (const auto it = paper.cases.find(key); it != paper.cases.end()) {
      c.paper = it->second;
      c.in_paper = true;
    }
    camp.cases.push_back(std::move(c));
  }
  // model, cohesion on first, distribution, radius
  std::stable_sort(camp.cases.begin(), camp.cases.end(), [](const Case& a, const Case& b) {
    const auto ka =
        std::make_tuple(a.key.model, !a.key.cohesion, a.key.distribution, a.key.radius_um);
    const auto kb =
        std::make_tuple(b.key.model, !b.key.cohesion, b.key.distribution, b.key.radius_um);
    return ka < kb;
  });
  return camp;
}

}  // namespace cohpack::report
