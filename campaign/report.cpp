// `cohpack report`: collection of a campaign's runs, the paper's tables, results.csv, the figure
// plans, the generated discussion and REPORT.md (see campaign/report.hpp).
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

namespace cohpack::report {

namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------------------------

namespace {

constexpr std::array<Distribution, 3> kDistributions = {Distribution::Mono, Distribution::Uniform,
                                                        Distribution::Gaussian};
constexpr std::array<NormalModel, 2> kModels = {NormalModel::Hertz, NormalModel::Hooke};

// The paper's set-up (Table 1 and its text), to say how far a campaign is from it.
struct PaperSetup {
  int count = 4500;
  double lx = 0.006, ly = 0.006;
  double initial_porosity = 0.75;
  double dt = 1e-8;
  double t_end = 0.2;
  double settle_speed = 1e-8;
  double density = 7870;
  double youngs_modulus = 200e9;
};
constexpr PaperSetup kPaper{};

std::string printf_string(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
std::string signed_fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*f", digits, v);
  return buf;
}
std::string sci(double v, int digits = 3) {  // significant digits
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  return buf;
}
std::string significant(double v, int digits) {  // trailing zeros kept: 0.1250, 44.8, 139
  char buf[64];
  std::snprintf(buf, sizeof buf, "%#.*g", digits, v);
  std::string s = buf;
  if (!s.empty() && s.back() == '.') s.pop_back();  // %#g keeps the point of "139."
  return s;
}
std::string signed_sci(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*e", digits - 1, v);
  return buf;
}
std::string general(double v, int digits = 4) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}
std::string count_of(std::size_t n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}
std::string percent(double fraction) {
  return printf_string("%.0f%%", 100.0 * fraction);
}

const char* model_title(NormalModel m) {
  return m == NormalModel::Hertz ? "Hertz" : "Hooke";
}
const char* model_long_title(NormalModel m) {
  return m == NormalModel::Hertz ? "Modified Gran-Hertz-History" : "Gran-Hooke-History";
}
const char* cohesion_title(bool coh) {
  return coh ? "with cohesion" : "without cohesion";
}
const char* cohesion_tag(bool coh) {
  return coh ? "coh" : "nocoh";
}
const char* dist_title(Distribution d) {
  switch (d) {
    case Distribution::Mono:
      return "mono-sized";
    case Distribution::Uniform:
      return "uniform";
    case Distribution::Gaussian:
      return "Gaussian";
  }
  return "?";
}
int dist_index(Distribution d) {
  return d == Distribution::Mono ? 0 : d == Distribution::Uniform ? 1 : 2;
}

// The paper's table of a (model, cohesion) pair and of a quantity.
int paper_table(NormalModel m, bool coh, Quantity q) {
  if (q == Quantity::MeanNetForce) return m == NormalModel::Hertz ? 6 : 7;
  if (coh) return m == NormalModel::Hertz ? 2 : 3;
  return m == NormalModel::Hertz ? 4 : 5;
}

bool parse_double(const std::string& text, double& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return errno == 0 && end == text.c_str() + text.size() && std::isfinite(out);
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot be read");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A CSV field, quoted when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}
std::string csv_number(const std::optional<double>& v) {
  if (!v) return {};
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", *v);
  return buf;
}

}  // namespace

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

// ---------------------------------------------------------------------------------------------
// results.csv
// ---------------------------------------------------------------------------------------------

namespace {

// Our value of a quantity, for a finished case only.
std::optional<double> ours(const Case& c, Quantity q) {
  if (!c.done()) return std::nullopt;
  switch (q) {
    case Quantity::Porosity:
      return c.run->porosity_bulk;
    case Quantity::Coordination:
      return c.run->coordination_mean;
    case Quantity::MeanNetForce:
      return c.run->net_force_mean;
  }
  return std::nullopt;
}
std::optional<double> paper_value(const Case& c, Quantity q) {
  const std::optional<PaperValue>& v = q == Quantity::Porosity       ? c.paper.porosity
                                       : q == Quantity::Coordination ? c.paper.coordination
                                                                     : c.paper.net_force;
  return v ? std::optional<double>(v->value) : std::nullopt;
}
std::optional<double> difference(const Case& c, Quantity q) {
  const auto a = ours(c, q), b = paper_value(c, q);
  return a && b ? std::optional<double>(*a - *b) : std::nullopt;
}
std::optional<double> ratio(const Case& c, Quantity q) {
  const auto a = ours(c, q), b = paper_value(c, q);
  return a && b && *b != 0 ? std::optional<double>(*a / *b) : std::nullopt;
}
std::optional<double> settling_time(const Case& c) {
  return c.run && c.status == CaseStatus::Settled ? std::optional<double>(c.run->sim_time)
                                                  : std::nullopt;
}

}  // namespace

void write_results_csv(const Campaign& camp, const fs::path& file) {
  write_file_atomic(file, [&](std::ostream& out) {
    out << "case,model,cohesion,distribution,radius_um,status,stop_reason,scene,run_dir,"
           "particles,radius_mean_m,radius_std_m,settling_time_s,sim_time_s,steps,wall_s,"
           "particle_steps_per_s,threads,segments,porosity,porosity_core,coordination,"
           "coordination_core,net_force_N,pair_normal_force_N,weight_N,paper_porosity,"
           "paper_coordination,"
           "paper_net_force_N,diff_porosity,diff_coordination,diff_net_force_N,"
           "ratio_net_force,sjkr_over_weight,vdw_over_weight,paper_tables";
    for (const BeyondPaperQuantity& q : kBeyondPaper) out << ',' << q.column;
    out << '\n';
    for (const Case& c : camp.cases) {
      const RunData* r = c.run ? &*c.run : nullptr;
      const bool done = c.done();
      const auto opt = [](bool have, double v) {
        return have ? std::optional<double>(v) : std::nullopt;
      };
      std::string tables;
      std::set<int> ts;
      for (const auto* v : {&c.paper.porosity, &c.paper.coordination, &c.paper.net_force})
        if (*v) ts.insert((*v)->table);
      for (int t : ts) {
        if (!tables.empty()) tables += ' ';
        tables += std::to_string(t);
      }
      const CohesionRatios* cr = c.cohesion_ratios ? &*c.cohesion_ratios : nullptr;
      std::vector<std::string> f = {
          c.name,
          to_string(c.key.model),
          cohesion_tag(c.key.cohesion),
          to_string(c.key.distribution),
          std::to_string(c.key.radius_um),
          to_string(c.status),
          r ? r->stop_reason : "",
          c.scene_file ? c.scene_file->string() : "",
          c.scene_file ? c.run_dir.string() : "",
          r ? std::to_string(r->particles) : "",
          csv_number(opt(r, r ? r->radius_mean : 0)),
          csv_number(opt(r, r ? r->radius_std : 0)),
          csv_number(settling_time(c)),
          csv_number(opt(r, r ? r->sim_time : 0)),
          r ? std::to_string(r->steps) : "",
          csv_number(opt(r, r ? r->wall_seconds : 0)),
          csv_number(opt(r, r ? r->particle_steps_per_second : 0)),
          r ? std::to_string(r->threads) : "",
          r ? std::to_string(r->segments) : "",
          csv_number(ours(c, Quantity::Porosity)),
          csv_number(done ? r->porosity_core : std::nullopt),
          csv_number(ours(c, Quantity::Coordination)),
          csv_number(done ? r->coordination_core : std::nullopt),
          csv_number(ours(c, Quantity::MeanNetForce)),
          csv_number(done ? r->pair_normal_force_mean : std::nullopt),
          csv_number(done ? std::optional<double>(r->weight()) : std::nullopt),
          csv_number(paper_value(c, Quantity::Porosity)),
          csv_number(paper_value(c, Quantity::Coordination)),
          csv_number(paper_value(c, Quantity::MeanNetForce)),
          csv_number(difference(c, Quantity::Porosity)),
          csv_number(difference(c, Quantity::Coordination)),
          csv_number(difference(c, Quantity::MeanNetForce)),
          csv_number(ratio(c, Quantity::MeanNetForce)),
          csv_number(cr ? cr->sjkr_over_weight : std::nullopt),
          csv_number(cr ? cr->vdw_over_weight : std::nullopt),
          tables,
      };
      for (std::size_t k = 0; k < kBeyondPaperCount; ++k)
        f.push_back(csv_number(done ? r->beyond_paper[k] : std::nullopt));
      for (std::size_t k = 0; k < f.size(); ++k) out << (k ? "," : "") << csv_field(f[k]);
      out << '\n';
    }
  });
}

// ---------------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------------

namespace {

std::vector<int> campaign_radii(const Campaign& camp) {
  std::set<int> r;
  for (const Case& c : camp.cases) r.insert(c.key.radius_um);
  return {r.begin(), r.end()};
}

// The paper's figure of the RDF at a radius (Figures 7-11), 0 if none.
int paper_rdf_figure(int radius_um) {
  switch (radius_um) {
    case 75:
      return 7;
    case 85:
      return 8;
    case 100:
      return 9;
    case 110:
      return 10;
    case 120:
      return 11;
  }
  return 0;
}
// The paper's force-distribution figure (75 um only): 12 Gaussian, 13 mono, 14 uniform.
int paper_force_figure(int radius_um, Distribution d) {
  if (radius_um != 75) return 0;
  return d == Distribution::Gaussian ? 12 : d == Distribution::Mono ? 13 : 14;
}

std::string radius_tag(int radius_um) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "R%03d", radius_um);
  return buf;
}

FigurePlan against_radius(const Campaign& camp, Quantity q, NormalModel m, bool coh) {
  FigurePlan p;
  p.kind = q == Quantity::Porosity ? FigureKind::Porosity : FigureKind::Coordination;
  p.model = m;
  p.cohesion = coh;
  const std::string what = q == Quantity::Porosity ? "porosity" : "coordination";
  p.file = "figures/" + what + "-" + to_string(m) + "-" + cohesion_tag(coh) + ".png";
  p.title = std::string(q == Quantity::Porosity ? "Porosity" : "Coordination number") + ": " +
            model_title(m) + ", " + cohesion_title(coh);
  p.note =
      "solid: cohpack, dashed: the paper (Table " + std::to_string(paper_table(m, coh, q)) + ")";
  p.x_title = "mean radius [µm]";
  p.y_title = q == Quantity::Porosity ? "porosity [-]" : "mean coordination number [-]";
  p.y_from_zero = false;
  p.x_from_zero = false;
  p.legend_bottom = q == Quantity::Coordination;  // rising curves leave that corner free
  if (const std::vector<int> radii = campaign_radii(camp); !radii.empty())
    p.x_range = std::make_pair(radii.front() - 5.0, radii.back() + 5.0);
  p.caption = std::string(q == Quantity::Porosity ? "Porosity" : "Coordination number") +
              " against mean radius, " + model_long_title(m) + " " + cohesion_title(coh) +
              " (cf. the paper's Figure " + (q == Quantity::Porosity ? "5" : "6") +
              (m == NormalModel::Hertz ? " (a)" : " (b)") + ")";
  for (const Distribution d : kDistributions) {
    FigureSeries o, pp;
    o.label = std::string(dist_title(d)) + " (cohpack)";
    pp.label = std::string(dist_title(d)) + " (paper)";
    o.color = pp.color = dist_index(d);
    pp.dashed = true;
    for (const Case& c : camp.cases) {
      if (c.key.model != m || c.key.cohesion != coh || c.key.distribution != d) continue;
      if (const auto v = ours(c, q)) {
        o.x.push_back(c.key.radius_um);
        o.y.push_back(*v);
      }
      if (const auto v = paper_value(c, q)) {
        pp.x.push_back(c.key.radius_um);
        pp.y.push_back(*v);
      }
    }
    if (!o.x.empty()) p.series.push_back(std::move(o));
    if (!pp.x.empty()) p.series.push_back(std::move(pp));
  }
  return p;
}

}  // namespace

std::vector<FigurePlan> figure_plans(const Campaign& camp) {
  std::vector<FigurePlan> plans;
  for (const Quantity q : {Quantity::Porosity, Quantity::Coordination})
    for (const NormalModel m : kModels)
      for (const bool coh : {true, false}) {
        FigurePlan p = against_radius(camp, q, m, coh);
        if (!p.series.empty()) plans.push_back(std::move(p));
      }
  const std::vector<int> radii = campaign_radii(camp);
  for (const int r : radii)
    for (const NormalModel m : kModels)
      for (const bool coh : {true, false}) {
        FigurePlan p;
        p.kind = FigureKind::Rdf;
        p.model = m;
        p.cohesion = coh;
        p.radius_um = r;
        p.file =
            "figures/rdf-" + radius_tag(r) + "-" + to_string(m) + "-" + cohesion_tag(coh) + ".png";
        p.title = "g(r), R = " + std::to_string(r) + " µm: " + model_title(m) + ", " +
                  cohesion_title(coh);
        p.x_title = "r / mean diameter [-]";
        p.y_title = "g(r) [-]";
        const int fig = paper_rdf_figure(r);
        p.caption = "Radial distribution function, mean radius " + std::to_string(r) + " µm, " +
                    model_long_title(m) + " " + cohesion_title(coh) +
                    (fig ? " (cf. the paper's Figure " + std::to_string(fig) + ")" : "");
        for (const Distribution d : kDistributions) {
          const Case* c = camp.find({m, coh, d, r});
          if (!c || !c->done() || c->run->rdf.empty()) continue;
          FigureSeries s;
          s.label = dist_title(d);
          p.note += (p.note.empty() ? "" : "; ") + std::string(dist_title(d)) + ": " +
                    std::to_string(c->run->particles) + " particles";
          s.color = dist_index(d);
          s.markers = false;
          s.x = c->run->rdf.x;
          s.y = c->run->rdf.y;
          p.series.push_back(std::move(s));
        }
        if (!p.series.empty()) plans.push_back(std::move(p));
      }
  for (const int r : radii)
    for (const Distribution d : kDistributions) {
      FigurePlan p;
      p.kind = FigureKind::ForceDistribution;
      p.radius_um = r;
      p.distribution = d;
      p.file = "figures/force-" + radius_tag(r) + "-" + to_string(d) + ".png";
      p.title = "Net contact force, R = " + std::to_string(r) + " µm, " + dist_title(d);
      p.note = "per particle |F_i|, every force but gravity";
      std::string counts;
      p.x_title = "net contact force |F| [µN]";
      p.y_title = "probability density [1/µN]";
      const int fig = paper_force_figure(r, d);
      p.caption = "Distribution of the net contact force, mean radius " + std::to_string(r) +
                  " µm, " + dist_title(d) +
                  (fig ? " (cf. the paper's Figure " + std::to_string(fig) + ")" : "");
      int color = 0;
      for (const NormalModel m : kModels)
        for (const bool coh : {true, false}) {
          const int this_color = color++;
          const Case* c = camp.find({m, coh, d, r});
          if (!c || !c->done() || c->run->net_force_pdf.empty()) continue;
          FigureSeries s;
          s.label = std::string(model_title(m)) + ", " + cohesion_title(coh);
          counts += (counts.empty() ? "" : ", ") + std::to_string(c->run->particles);
          s.color = this_color;
          s.markers = false;
          for (std::size_t k = 0; k < c->run->net_force_pdf.x.size(); ++k) {
            s.x.push_back(c->run->net_force_pdf.x[k] * 1e6);   // N -> µN
            s.y.push_back(c->run->net_force_pdf.y[k] * 1e-6);  // 1/N -> 1/µN
          }
          p.series.push_back(std::move(s));
        }
      if (!counts.empty()) p.note += " (" + counts + " particles)";
      if (!p.series.empty()) plans.push_back(std::move(p));
    }
  return plans;
}

// ---------------------------------------------------------------------------------------------
// Trends and discussion
// ---------------------------------------------------------------------------------------------

Verdict verdict(int holds, int of) {
  if (of <= 0) return Verdict::NoData;
  const double f = double(holds) / double(of);
  if (f >= 0.8) return Verdict::Holds;
  if (f >= 0.5) return Verdict::Partly;
  return Verdict::DoesNotHold;
}

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::Holds:
      return "holds";
    case Verdict::Partly:
      return "partly";
    case Verdict::DoesNotHold:
      return "does not hold";
    case Verdict::NoData:
      return "no data";
  }
  return "?";
}

namespace {

using Value = std::function<std::optional<double>(const Case&)>;
Value ours_of(Quantity q) {
  return [q](const Case& c) { return ours(c, q); };
}
Value paper_of(Quantity q) {
  return [q](const Case& c) { return paper_value(c, q); };
}

struct Tally {
  int holds = 0, of = 0;
  std::vector<double> values;  // the differences behind it (for means)
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? 0.0 : s / double(values.size());
  }
};

// At each (model, cohesion, radius) with all three distributions: v(asc[0]) < v(asc[1]) <
// v(asc[2]).
Tally order_tally(const Campaign& camp, const Value& v, const std::array<Distribution, 3>& asc) {
  Tally t;
  for (const NormalModel m : kModels)
    for (const bool coh : {true, false})
      for (const int r : campaign_radii(camp)) {
        std::array<std::optional<double>, 3> x;
        for (int k = 0; k < 3; ++k)
          if (const Case* c = camp.find({m, coh, asc[k], r})) x[k] = v(*c);
        if (!x[0] || !x[1] || !x[2]) continue;
        ++t.of;
        t.holds += int(*x[0] < *x[1] && *x[1] < *x[2]);
      }
  return t;
}

// Consecutive radii of each (model, cohesion, distribution): rising (or falling) values.
Tally radius_tally(const Campaign& camp, const Value& v, std::optional<bool> coh_only,
                   bool rising) {
  Tally t;
  for (const NormalModel m : kModels)
    for (const bool coh : {true, false}) {
      if (coh_only && *coh_only != coh) continue;
      for (const Distribution d : kDistributions) {
        std::optional<double> prev;
        for (const int r : campaign_radii(camp)) {
          const Case* c = camp.find({m, coh, d, r});
          const std::optional<double> x = c ? v(*c) : std::nullopt;
          if (!x) continue;
          if (prev) {
            ++t.of;
            t.holds += int(rising ? *x > *prev : *x < *prev);
            t.values.push_back(*x - *prev);
          }
          prev = x;
        }
      }
    }
  return t;
}

// The cases `first` picks, each paired with the case partner_of(its key) names; `holds(a, b)`
// of the two values, values: a - b.
Tally paired_tally(const Campaign& camp, const Value& v,
                   const std::function<bool(double, double)>& holds,
                   const std::function<bool(const CaseKey&)>& first,
                   const std::function<CaseKey(CaseKey)>& partner_of) {
  Tally t;
  for (const Case& c : camp.cases) {
    if (!first(c.key)) continue;
    const Case* o = camp.find(partner_of(c.key));
    const auto a = v(c);
    const auto b = o ? v(*o) : std::nullopt;
    if (!a || !b) continue;
    ++t.of;
    t.holds += int(holds(*a, *b));
    t.values.push_back(*a - *b);
  }
  return t;
}

// Pairs (with, without cohesion) of the same model, distribution and radius; `holds(with,
// without)`; values: with - without. model_only: one model.
Tally cohesion_tally(const Campaign& camp, const Value& v,
                     const std::function<bool(double, double)>& holds,
                     std::optional<NormalModel> model_only = std::nullopt) {
  return paired_tally(
      camp, v, holds,
      [&](const CaseKey& k) { return k.cohesion && (!model_only || k.model == *model_only); },
      [](CaseKey k) {
        k.cohesion = false;
        return k;
      });
}

// Pairs (Hertz, Hooke) of the same cohesion, distribution and radius; values: Hertz - Hooke.
Tally model_tally(const Campaign& camp, const Value& v,
                  const std::function<bool(double, double)>& holds) {
  return paired_tally(
      camp, v, holds, [](const CaseKey& k) { return k.model == NormalModel::Hertz; },
      [](CaseKey k) {
        k.model = NormalModel::Hooke;
        return k;
      });
}

TrendCheck make_check(std::string claim, const Tally& o, const Tally& p, std::string detail = {}) {
  TrendCheck t;
  t.claim = std::move(claim);
  t.ours_holds = o.holds;
  t.ours_of = o.of;
  t.paper_holds = p.holds;
  t.paper_of = p.of;
  t.detail = std::move(detail);
  return t;
}

std::string mean_detail(const std::string& what, const Tally& o, const Tally& p, int digits) {
  std::string s = what + ": cohpack ";
  s += o.values.empty()
           ? "n/a"
           : signed_fixed(o.mean(), digits) + " (" + count_of(o.values.size(), "pair") + ")";
  s += ", paper ";
  s += p.values.empty()
           ? "n/a"
           : signed_fixed(p.mean(), digits) + " (" + count_of(p.values.size(), "pair") + ")";
  return s;
}

const auto rel_close = [](double tol) {
  return [tol](double a, double b) {
    return std::abs(a - b) <= tol * std::max(std::abs(a), std::abs(b));
  };
};

}  // namespace

std::vector<TrendCheck> trend_checks(const Campaign& camp) {
  using D = Distribution;
  const Quantity P = Quantity::Porosity, Z = Quantity::Coordination, F = Quantity::MeanNetForce;
  std::vector<TrendCheck> out;
  {
    const std::array<D, 3> asc = {D::Mono, D::Uniform, D::Gaussian};
    out.push_back(
        make_check("Gaussian beds are the loosest, mono-sized the densest (porosity "
                   "mono < uniform < Gaussian at each model, cohesion and radius)",
                   order_tally(camp, ours_of(P), asc), order_tally(camp, paper_of(P), asc)));
  }
  {
    const std::array<D, 3> asc = {D::Gaussian, D::Uniform, D::Mono};
    out.push_back(make_check("Coordination is lowest for Gaussian and highest for mono-sized",
                             order_tally(camp, ours_of(Z), asc),
                             order_tally(camp, paper_of(Z), asc)));
  }
  out.push_back(make_check("Porosity falls as the radius grows, with cohesion",
                           radius_tally(camp, ours_of(P), true, false),
                           radius_tally(camp, paper_of(P), true, false)));
  out.push_back(make_check(
      "Porosity falls as the radius grows, without cohesion (the paper: "
      "more slowly; about constant for mono-sized)",
      radius_tally(camp, ours_of(P), false, false), radius_tally(camp, paper_of(P), false, false)));
  out.push_back(make_check("Coordination rises with the radius",
                           radius_tally(camp, ours_of(Z), std::nullopt, true),
                           radius_tally(camp, paper_of(Z), std::nullopt, true)));
  {
    const auto looser = [](double with, double without) { return with - without > kPorosityAlike; };
    const Tally o = cohesion_tally(camp, ours_of(P), looser);
    const Tally p = cohesion_tally(camp, paper_of(P), looser);
    out.push_back(make_check("Cohesion makes the bed looser (porosity with cohesion more than " +
                                 fixed(kPorosityAlike, 2) + " above that without)",
                             o, p,
                             mean_detail("mean porosity with minus without cohesion", o, p, 3)));
  }
  {
    const Tally o = cohesion_tally(camp, ours_of(Z), rel_close(kCoordinationAlike));
    const Tally p = cohesion_tally(camp, paper_of(Z), rel_close(kCoordinationAlike));
    out.push_back(
        make_check("Cohesion does not change the coordination number (within " +
                       percent(kCoordinationAlike) + ")",
                   o, p, mean_detail("mean coordination with minus without cohesion", o, p, 2)));
  }
  {
    const auto close = [](double a, double b) { return std::abs(a - b) <= kPorosityAlike; };
    const Tally o = model_tally(camp, ours_of(P), close);
    const Tally p = model_tally(camp, paper_of(P), close);
    out.push_back(make_check(
        "Hertz and Hooke give alike porosities (within " + fixed(kPorosityAlike, 2) + ")", o, p,
        mean_detail("mean porosity Hertz minus Hooke", o, p, 3)));
  }
  {
    const Tally o = model_tally(camp, ours_of(Z), rel_close(kCoordinationAlike));
    const Tally p = model_tally(camp, paper_of(Z), rel_close(kCoordinationAlike));
    out.push_back(make_check("Hertz and Hooke give alike coordination numbers (within " +
                                 percent(kCoordinationAlike) + ")",
                             o, p, mean_detail("mean coordination Hertz minus Hooke", o, p, 2)));
  }
  out.push_back(
      make_check("Hertz and Hooke give alike mean net forces (within " + percent(kForceAlike) + ")",
                 model_tally(camp, ours_of(F), rel_close(kForceAlike)),
                 model_tally(camp, paper_of(F), rel_close(kForceAlike))));
  out.push_back(make_check("The mean net force grows with the radius",
                           radius_tally(camp, ours_of(F), std::nullopt, true),
                           radius_tally(camp, paper_of(F), std::nullopt, true)));
  {
    const std::array<D, 3> asc = {D::Mono, D::Gaussian, D::Uniform};
    out.push_back(
        make_check("The mean net force is largest for uniform, then Gaussian, "
                   "smallest for mono-sized",
                   order_tally(camp, ours_of(F), asc), order_tally(camp, paper_of(F), asc)));
  }
  return out;
}

namespace {

std::string tally_text(int holds, int of) {
  if (of == 0) return "no data";
  return std::to_string(holds) + "/" + std::to_string(of) + " (" + to_string(verdict(holds, of)) +
         ")";
}

// Least-squares slope of ln y against ln x (nullopt with fewer than two distinct x).
std::optional<double> log_slope(const std::vector<std::pair<double, double>>& xy) {
  std::set<double> xs;
  double sx = 0, sy = 0;
  std::size_t n = 0;
  for (const auto& [x, y] : xy)
    if (x > 0 && y > 0) {
      xs.insert(x);
      sx += std::log(x);
      sy += std::log(y);
      ++n;
    }
  if (xs.size() < 2) return std::nullopt;
  const double mx = sx / double(n), my = sy / double(n);
  double sxx = 0, sxy = 0;
  for (const auto& [x, y] : xy)
    if (x > 0 && y > 0) {
      sxx += (std::log(x) - mx) * (std::log(x) - mx);
      sxy += (std::log(x) - mx) * (std::log(y) - my);
    }
  return sxy / sxx;
}

// m g of a particle of the case's mean radius: the run's bed, else the scene's draw, else the
// paper's material at the nominal radius [N].
double case_weight(const Case& c) {
  if (c.run && c.run->density > 0) return c.run->weight();
  if (c.cohesion_ratios && c.cohesion_ratios->weight > 0) return c.cohesion_ratios->weight;
  return sphere_mass(kPaper.density, c.key.radius_um * 1e-6) * 9.81;
}

std::string range_text(const std::vector<double>& v, const std::function<std::string(double)>& f) {
  if (v.empty()) return "n/a";
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  if (f(*lo) == f(*hi)) return f(*lo);
  return f(*lo) + " to " + f(*hi);
}

// The largest |ours - paper| of a quantity among the finished cases, as text.
std::string largest_differences(const Campaign& camp, Quantity q, int digits, std::size_t n) {
  std::vector<std::pair<double, const Case*>> d;
  for (const Case& c : camp.cases)
    if (const auto v = difference(c, q)) d.emplace_back(*v, &c);
  std::sort(d.begin(), d.end(),
            [](const auto& a, const auto& b) { return std::abs(a.first) > std::abs(b.first); });
  std::string s;
  for (std::size_t k = 0; k < std::min(n, d.size()); ++k)
    s += (k ? ", " : "") + d[k].second->name + " " + signed_fixed(d[k].first, digits);
  return s;
}

// Scene parameters that differ from the paper's set-up, with how many scenes do so.
std::vector<std::string> setup_deviations(const Campaign& camp) {
  struct Param {
    const char* name;
    double paper;
    std::function<std::optional<double>(const Scene&)> get;
  };
  const std::vector<Param> params = {
      {"particles.count", double(kPaper.count),
       [](const Scene& s) { return double(s.particles.count); }},
      {"box.lx", kPaper.lx, [](const Scene& s) { return s.box.lx; }},
      {"box.ly", kPaper.ly, [](const Scene& s) { return s.box.ly; }},
      {"box.initial_porosity", kPaper.initial_porosity,
       [](const Scene& s) { return s.box.initial_porosity; }},
      {"run.dt", kPaper.dt, [](const Scene& s) { return s.run.dt; }},
      {"run.t_end", kPaper.t_end, [](const Scene& s) { return s.run.t_end; }},
      {"run.settle_speed", kPaper.settle_speed, [](const Scene& s) { return s.run.settle_speed; }},
      {"material.density", kPaper.density, [](const Scene& s) { return s.material.density; }},
      {"material.youngs_modulus", kPaper.youngs_modulus,
       [](const Scene& s) { return s.material.youngs_modulus; }},
  };
  std::vector<std::string> out;
  std::size_t scenes = 0;
  for (const Case& c : camp.cases) scenes += c.scene.has_value();
  for (const Param& p : params) {
    std::map<std::string, int> values;  // value as text -> scenes
    int differ = 0;
    for (const Case& c : camp.cases) {
      if (!c.scene) continue;
      const std::optional<double> v = p.get(*c.scene);
      if (v && std::abs(*v - p.paper) <= 1e-9 * std::abs(p.paper)) continue;
      ++differ;
      ++values[v ? general(*v) : std::string("unset")];
    }
    if (differ == 0) continue;
    std::string s = std::string("`") + p.name + "` " + general(p.paper) + " in the paper; here ";
    bool first = true;
    for (const auto& [v, n] : values) {
      s += (first ? "" : ", ") + v + " (" + std::to_string(n) + " of " + std::to_string(scenes) +
           " scenes)";
      first = false;
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace

std::string discussion(const Campaign& camp) {
  std::ostringstream md;
  const std::vector<TrendCheck> checks = trend_checks(camp);
  md << "### The paper's trends, tested\n\n"
     << "Each claim is tested on every comparison our finished runs allow, and on the same "
        "comparisons over the paper's own Tables 2-7 (\"holds\": at least 80% agree, "
        "\"partly\": at least 50%).\n\n"
     << "| claim | cohpack | the paper's tables |\n| --- | --- | --- |\n";
  for (const TrendCheck& t : checks)
    md << "| " << t.claim << " | " << tally_text(t.ours_holds, t.ours_of) << " | "
       << tally_text(t.paper_holds, t.paper_of) << " |\n";
  md << "\n";
  for (const TrendCheck& t : checks)
    if (!t.detail.empty()) md << "- " << t.detail << ".\n";
  md << "\n";

  // Cohesion against weight, from `cohpack check`.
  md << "### Cohesive force against weight (`cohpack check`)\n\n";
  std::vector<double> sjkr, vdw, vdw_jump;
  std::string rows;
  for (const Case& c : camp.cases) {
    if (!c.key.cohesion || !c.cohesion_ratios) continue;
    const CohesionRatios& r = *c.cohesion_ratios;
    const auto cell = [](const std::optional<double>& v) { return v ? sci(*v) : std::string("—"); };
    rows += "| " + c.name + " | " + fixed(r.mean_radius * 1e6, 2) + " | " + sci(r.weight) + " | " +
            cell(r.sjkr_over_weight) + " | " + cell(r.vdw_over_weight) + " | " +
            cell(r.vdw_jump_over_weight) + " |\n";
    if (r.sjkr_over_weight) sjkr.push_back(*r.sjkr_over_weight);
    if (r.vdw_over_weight) vdw.push_back(*r.vdw_over_weight);
    if (r.vdw_jump_over_weight) vdw_jump.push_back(*r.vdw_jump_over_weight);
  }
  if (rows.empty()) {
    md << "No cohesive scene in the campaign.\n\n";
  } else {
    md << "For the mean radius of each cohesive scene (radii drawn as the run draws them): the "
          "SJKR force at the resting overlap on the floor, the van der Waals force at h_min "
          "(touching) and at the cut-off gap, each over the particle weight m g.\n\n"
       << "| case | mean radius [µm] | weight m g [N] | SJKR / weight | vdW at h_min / weight | "
          "vdW at cut-off / weight |\n| --- | --- | --- | --- | --- | --- |\n"
       << rows << "\n";
    const auto s3 = [](double v) { return sci(v, 2); };
    md << "SJKR is " << range_text(sjkr, s3) << " of a particle's weight";
    if (!vdw.empty())
      md << "; van der Waals (Hertz only) is " << range_text(vdw, s3)
         << " times the weight at contact (h_min) and " << range_text(vdw_jump, s3)
         << " times it at the cut-off gap";
    md << ". The cohesion energy density 0.280 is used as LIGGGHTS uses it (J/m^3), which "
          "makes SJKR negligible against gravity.\n\n";
  }

  // Where and why we differ.
  md << "### Where and why the results differ from the paper\n\n";
  const std::vector<std::string> dev = setup_deviations(camp);
  if (!dev.empty()) {
    md << "- **Not the paper's set-up.** The scenes differ from the paper's in: ";
    for (std::size_t k = 0; k < dev.size(); ++k) md << (k ? "; " : "") << dev[k];
    md << ". Numbers that depend on the bed size (porosity and coordination near walls and "
          "surface, forces that grow with depth) are not expected to match the paper's.\n";
  }
  {
    std::vector<std::string> tend;
    for (const Case& c : camp.cases)
      if (c.status == CaseStatus::ReachedTEnd) tend.push_back(c.name);
    if (!tend.empty()) {
      md << "- **Not settled.** " << tend.size() << " run(s) reached t_end before the mean speed "
         << "fell below settle_speed; their beds may still have been moving: ";
      for (std::size_t k = 0; k < tend.size(); ++k) md << (k ? ", " : "") << tend[k];
      md << ".\n";
    }
  }
  // Porosity
  {
    std::vector<double> dc, dn;
    for (const Case& c : camp.cases)
      if (const auto d = difference(c, Quantity::Porosity))
        (c.key.cohesion ? dc : dn).push_back(*d);
    const auto mean = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return v.empty() ? 0.0 : s / double(v.size());
    };
    if (!dc.empty() || !dn.empty()) {
      md << "- **Porosity.** Mean cohpack minus paper: ";
      md << (dc.empty() ? "n/a"
                        : signed_fixed(mean(dc), 3) + " with cohesion (" +
                              count_of(dc.size(), "case") + ")");
      md << ", "
         << (dn.empty()
                 ? "n/a"
                 : signed_fixed(mean(dn), 3) + " without (" + count_of(dn.size(), "case") + ")");
      md << ". Largest differences: " << largest_differences(camp, Quantity::Porosity, 3, 3)
         << ".\n";
    }
    // Cohesion effect per model, against the cohesive force.
    const auto looser = [](double, double) { return true; };
    for (const NormalModel m : kModels) {
      const Tally o = cohesion_tally(camp, ours_of(Quantity::Porosity), looser, m);
      const Tally p = cohesion_tally(camp, paper_of(Quantity::Porosity), looser, m);
      if (o.values.empty()) continue;
      std::vector<double> sj, vw;
      for (const Case& c : camp.cases)
        if (c.key.cohesion && c.key.model == m && c.cohesion_ratios) {
          if (c.cohesion_ratios->sjkr_over_weight)
            sj.push_back(*c.cohesion_ratios->sjkr_over_weight);
          if (c.cohesion_ratios->vdw_over_weight) vw.push_back(*c.cohesion_ratios->vdw_over_weight);
        }
      const auto s2 = [](double v) { return sci(v, 2); };
      md << "- **Cohesion, " << model_title(m) << ".** With cohesion minus without, porosity: "
         << "cohpack " << signed_fixed(o.mean(), 3) << " (" << count_of(o.values.size(), "pair")
         << "), "
         << "the paper " << (p.values.empty() ? "n/a" : signed_fixed(p.mean(), 3)) << ". ";
      md << "Its cohesion is SJKR (" << range_text(sj, s2) << " of the weight)";
      if (!vw.empty())
        md << " and van der Waals (" << range_text(vw, s2) << " times the weight at contact)";
      md << ". ";
      const bool paper_loosens = !p.values.empty() && p.mean() > kPorosityAlike;
      const bool ours_loosens = o.mean() > kPorosityAlike;
      if (paper_loosens && !ours_loosens && vw.empty())
        md << "A force that small cannot hold a bed open against gravity, so our cohesive and "
              "non-cohesive beds pack alike. The paper's much looser cohesive beds point to a "
              "cohesion comparable to the weight (0.280 J/m^2 taken per unit contact area, or "
              "another SJKR implementation), not SJKR with k = 0.280 J/m^3.\n";
      else if (paper_loosens && !ours_loosens)
        md << "Even the van der Waals attraction, strong only within a few h_min of contact, "
              "does not loosen our beds as cohesion loosens the paper's.\n";
      else if (paper_loosens && ours_loosens)
        md << "Cohesion loosens our beds as it loosens the paper's"
           << (vw.empty() ? ".\n" : ", here through the van der Waals attraction at contact.\n");
      else
        md << "\n";
    }
  }
  // Coordination
  {
    std::vector<double> d;
    for (const Case& c : camp.cases)
      if (const auto v = difference(c, Quantity::Coordination)) d.push_back(*v);
    if (!d.empty()) {
      double s = 0;
      for (double x : d) s += x;
      md << "- **Coordination.** Counted as the paper counts it (centre distance < 1.01 "
            "(R_i + R_j), mean over all particles). Mean cohpack minus paper "
         << signed_fixed(s / double(d.size()), 2) << " (" << count_of(d.size(), "case")
         << "); largest: " << largest_differences(camp, Quantity::Coordination, 2, 3) << ".";
      // Bed depths in mean diameters: ours from the bed height, the paper's from its porosity
      // (4500 spheres of the mean radius on 6 mm x 6 mm).
      std::vector<double> ours_depth, paper_depth, all, core;
      for (const Case& c : camp.cases) {
        if (c.done() && c.run->bed_height && c.run->radius_mean > 0) {
          ours_depth.push_back(*c.run->bed_height / (2 * c.run->radius_mean));
          if (c.run->coordination_mean && c.run->coordination_core) {
            all.push_back(*c.run->coordination_mean);
            core.push_back(*c.run->coordination_core);
          }
        }
        if (c.paper.porosity) {
          const double R = c.key.radius_um * 1e-6;
          const double volume = kPaper.count * 4.0 / 3.0 * std::numbers::pi * R * R * R;
          paper_depth.push_back(volume / ((1 - c.paper.porosity->value) * kPaper.lx * kPaper.ly) /
                                (2 * R));
        }
      }
      const auto f1 = [](double v) { return fixed(v, 1); };
      if (!ours_depth.empty()) {
        md << " Our beds are " << range_text(ours_depth, f1) << " mean diameters deep";
        if (!paper_depth.empty())
          md << ", the paper's (from its porosities) " << range_text(paper_depth, f1);
        md << ". In beds that thin a large share of the particles touch the floor, a side wall "
              "or the free surface and so have fewer neighbours; that share falls as the radius "
              "(and with it the depth) grows, which raises the mean coordination with the radius "
              "even where the packing itself does not change.";
        if (!core.empty()) {
          double sa = 0, sc = 0;
          for (std::size_t k = 0; k < all.size(); ++k) {
            sa += all[k];
            sc += core[k];
          }
          md << " Away from them (the core, in " << count_of(core.size(), "run")
             << ") our mean coordination is " << fixed(sc / double(core.size()), 2) << ", against "
             << fixed(sa / double(all.size()), 2) << " over all particles.";
        }
      }
      md << "\n";
    }
  }
  // Forces
  {
    std::vector<std::pair<double, double>> paper_xy, ours_xy, pair_xy;
    std::vector<double> paper_w, ours_w;
    for (const Case& c : camp.cases) {
      if (c.paper.net_force && c.paper.net_force->note.empty()) {
        paper_xy.emplace_back(c.key.radius_um, c.paper.net_force->value);
        paper_w.push_back(c.paper.net_force->value / case_weight(c));
      }
      if (const auto f = ours(c, Quantity::MeanNetForce)) {
        ours_xy.emplace_back(c.key.radius_um, *f);
        ours_w.push_back(*f / case_weight(c));
        if (c.run->pair_normal_force_mean)
          pair_xy.emplace_back(c.key.radius_um, *c.run->pair_normal_force_mean);
      }
    }
    if (!ours_xy.empty()) {
      const auto f2 = [](double v) { return general(v, 2); };
      md << "- **Mean net force.** Ours is the mean over the particles of |F_i|, every force "
            "but gravity: at rest that is the particle's weight, and ours is "
         << range_text(ours_w, f2) << " m g. The paper's Tables 6-7 are " << range_text(paper_w, f2)
         << " m g (m g = " << sci(sphere_mass(kPaper.density, 75e-6) * 9.81, 2)
         << " N at R = 75 µm, not the \"order of 1e-12 N\" the paper gives for gravity).";
      const auto ps = log_slope(paper_xy), os = log_slope(ours_xy), qs = log_slope(pair_xy);
      if (ps) md << " The paper's value grows as R^" << fixed(*ps, 1);
      if (os) md << ", ours as R^" << fixed(*os, 1) << " (the weight: R^3)";
      if (qs) md << ", and our mean pair normal force as R^" << fixed(*qs, 1);
      if (ps || os) md << ".";
      md << " The paper's quantity grows faster than the weight, as a contact force does in a "
            "deeper bed, so it is probably not the per-particle resultant; results.csv also "
            "lists our mean pair normal force (`pair_normal_force_N`).\n";
    }
  }
  // Remarks on the paper's numbers.
  {
    std::map<std::string, std::vector<std::string>> notes;  // note -> cells
    for (const Case& c : camp.cases)
      for (const auto& [q, v] : {std::pair{Quantity::Porosity, &c.paper.porosity},
                                 std::pair{Quantity::Coordination, &c.paper.coordination},
                                 std::pair{Quantity::MeanNetForce, &c.paper.net_force}})
        if (*v && !(*v)->note.empty())
          notes[(*v)->note].push_back("Table " + std::to_string((*v)->table) + " " + c.name + " " +
                                      to_string(q) + " " + general((*v)->value, 3));
    if (!notes.empty()) {
      md << "- **Doubtful printed values** (kept as printed; see data/paper/README.md):";
      for (const auto& [note, cells] : notes) {
        md << " "
           << (cells.size() == 1
                   ? cells.front()
                   : cells.front() + " and " + std::to_string(cells.size() - 1) + " more")
           << ": " << note << ".";
      }
      md << "\n";
    }
  }
  md << "\n";
  return md.str();
}

// ---------------------------------------------------------------------------------------------
// REPORT.md
// ---------------------------------------------------------------------------------------------

namespace {

const char* kDash = "—";

std::string status_cell(const Case& c) {
  switch (c.status) {
    case CaseStatus::Settled:
      return "settled";
    case CaseStatus::ReachedTEnd:
      return "t_end (not settled)";
    case CaseStatus::Interrupted:
      return "**unfinished** (interrupted)";
    case CaseStatus::Failed:
      return "**unfinished** (failed)";
    case CaseStatus::Incomplete:
      return "**unfinished** (no summary)";
    case CaseStatus::Missing:
      return "**missing**";
    case CaseStatus::Foreign:
      return "**missing** (folder of another run)";
    case CaseStatus::NoScene:
      return "**no scene**";
  }
  return "?";
}

// Our value, the paper's (with a † when it has a note) and ours - paper.
struct Cells {
  std::string ours, paper, diff;
};
Cells cells(const Case& c, Quantity q) {
  const auto fmt = [q](double v) {
    return q == Quantity::Porosity       ? fixed(v, 3)
           : q == Quantity::Coordination ? fixed(v, 2)
                                         : sci(v, 3);
  };
  const auto sfmt = [q](double v) {
    return q == Quantity::Porosity       ? signed_fixed(v, 3)
           : q == Quantity::Coordination ? signed_fixed(v, 2)
                                         : signed_sci(v, 3);
  };
  Cells out{kDash, kDash, kDash};
  if (const auto v = ours(c, q)) out.ours = fmt(*v);
  const std::optional<PaperValue>& pv = q == Quantity::Porosity       ? c.paper.porosity
                                        : q == Quantity::Coordination ? c.paper.coordination
                                                                      : c.paper.net_force;
  if (pv) out.paper = fmt(pv->value) + (pv->note.empty() ? "" : " †");
  if (const auto d = difference(c, q)) out.diff = sfmt(*d);
  return out;
}

// The † remarks of the paper values used in a table, one line per remark.
std::string dagger_notes(const std::vector<const Case*>& rows, std::initializer_list<Quantity> qs) {
  std::vector<std::pair<std::string, std::vector<std::string>>> groups;  // note -> cells
  for (const Case* c : rows)
    for (const Quantity q : qs) {
      const std::optional<PaperValue>& pv = q == Quantity::Porosity       ? c->paper.porosity
                                            : q == Quantity::Coordination ? c->paper.coordination
                                                                          : c->paper.net_force;
      if (!pv || pv->note.empty()) continue;
      auto it = std::find_if(groups.begin(), groups.end(),
                             [&](const auto& g) { return g.first == pv->note; });
      if (it == groups.end()) it = groups.insert(groups.end(), {pv->note, {}});
      it->second.push_back(std::string(to_string(q)) + " " + c->name + " (" +
                           general(pv->value, 3) + ")");
    }
  std::string s;
  for (const auto& [note, cells] : groups) {
    s += "- †";
    for (std::size_t k = 0; k < cells.size(); ++k) s += (k ? ", " : " ") + cells[k];
    s += ": " + note + "\n";
  }
  return s;
}

std::vector<const Case*> rows_of(const Campaign& camp, NormalModel m,
                                 std::optional<bool> coh = std::nullopt) {
  std::vector<const Case*> rows;
  for (const Case& c : camp.cases)
    if (c.key.model == m && (!coh || c.key.cohesion == *coh)) rows.push_back(&c);
  std::stable_sort(rows.begin(), rows.end(), [](const Case* a, const Case* b) {
    return std::make_tuple(a->key.radius_um, a->key.distribution, !a->key.cohesion) <
           std::make_tuple(b->key.radius_um, b->key.distribution, !b->key.cohesion);
  });
  return rows;
}

const FigurePlan* find_figure(const std::vector<FigurePlan>& figs, FigureKind kind,
                              const std::function<bool(const FigurePlan&)>& match) {
  for (const FigurePlan& f : figs)
    if (f.kind == kind && match(f)) return &f;
  return nullptr;
}
std::string image_cell(const FigurePlan* f) {
  if (!f) return "(no finished run)";
  return "![" + f->caption + "](" + f->file + ")";
}

std::string case_list(const Campaign& camp, const std::function<bool(const Case&)>& pick) {
  std::string s;
  for (const Case& c : camp.cases) {
    if (!pick(c)) continue;
    if (!s.empty()) s += ", ";
    s += c.name;
    if (!c.run_name.empty() && c.run_name != c.name) s += " (`" + c.run_name + "`)";
  }
  return s;
}

}  // namespace

std::string markdown(const Campaign& camp, const std::vector<FigurePlan>& figs) {
  std::ostringstream md;
  const std::size_t total = camp.cases.size(), done = camp.finished_count();
  md << "# cohpack report: Tayeb et al., Tables 2-7 and Figures 5-14\n\n";
  if (camp.complete())
    md << "All " << total << " cases finished.\n\n";
  else
    md << "> **PARTIAL REPORT: " << done << " of " << total << " cases finished.** The others "
       << "are listed below and shown as " << kDash << "; every comparison, figure and trend "
       << "below uses the finished cases only.\n\n";
  md << "Scenes: ";
  for (std::size_t k = 0; k < camp.scene_inputs.size(); ++k)
    md << (k ? ", " : "") << "`" << camp.scene_inputs[k].string() << "`";
  md << ". Runs: "
     << (camp.runs_root.empty() ? std::string("each scene's output folder (`out/<run.name>`)")
                                : "`" + camp.runs_root.string() + "/<run.name>`")
     << ". Paper values: " << camp.paper_source
     << ". Cases are matched to the paper by the scenes' model, cohesion, size distribution and "
        "mean radius. Every number is also in `results.csv`.\n\n";

  // Status
  md << "## Status\n\n| status | cases |\n| --- | --- |\n";
  for (const CaseStatus s :
       {CaseStatus::Settled, CaseStatus::ReachedTEnd, CaseStatus::Interrupted, CaseStatus::Failed,
        CaseStatus::Incomplete, CaseStatus::Foreign, CaseStatus::Missing, CaseStatus::NoScene})
    if (const std::size_t n = camp.count(s)) md << "| " << to_string(s) << " | " << n << " |\n";
  md << "\n";
  const auto list = [&](const char* what, const std::function<bool(const Case&)>& pick) {
    const std::string s = case_list(camp, pick);
    if (!s.empty()) md << "- " << what << ": " << s << "\n";
  };
  list("**Missing** (no run folder)",
       [](const Case& c) { return c.status == CaseStatus::Missing; });
  list("**Missing** (the folder holds another run)",
       [](const Case& c) { return c.status == CaseStatus::Foreign; });
  list("**Unfinished** (interrupted, failed, or no summary.json yet)", [](const Case& c) {
    return c.status == CaseStatus::Interrupted || c.status == CaseStatus::Failed ||
           c.status == CaseStatus::Incomplete;
  });
  list("**No scene** in the campaign (paper values only)",
       [](const Case& c) { return c.status == CaseStatus::NoScene; });
  list("Not in the paper's tables",
       [](const Case& c) { return !c.in_paper && c.status != CaseStatus::NoScene; });
  for (const Case& c : camp.cases)
    if (c.status == CaseStatus::Foreign || c.status == CaseStatus::Failed ||
        c.status == CaseStatus::Incomplete)
      md << "  - " << c.name << ": " << c.status_detail << "\n";
  md << "\n";

  // Tables 2-5: Hertz and Hooke with cohesion, then without
  for (const bool coh : {true, false})
    for (const NormalModel m : kModels) {
      const int table = paper_table(m, coh, Quantity::Porosity);
      const std::vector<const Case*> rows = rows_of(camp, m, coh);
      if (rows.empty()) continue;
      md << "## Table " << table << ": porosity and coordination number, " << model_long_title(m)
         << " model " << cohesion_title(coh) << "\n\n"
         << "| radius [µm] | distribution | status | porosity: cohpack | paper | diff | "
            "coordination: cohpack | paper | diff |\n"
         << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
      for (const Case* c : rows) {
        const Cells p = cells(*c, Quantity::Porosity), z = cells(*c, Quantity::Coordination);
        md << "| " << c->key.radius_um << " | " << dist_title(c->key.distribution) << " | "
           << status_cell(*c) << " | " << p.ours << " | " << p.paper << " | " << p.diff << " | "
           << z.ours << " | " << z.paper << " | " << z.diff << " |\n";
      }
      md << "\ndiff = cohpack - paper. Porosity: `analysis.porosity.bulk` of summary.json; "
            "coordination: `analysis.coordination.mean`.\n"
         << dagger_notes(rows, {Quantity::Porosity, Quantity::Coordination}) << "\n";
    }
  // Tables 6-7
  for (const NormalModel m : kModels) {
    const std::vector<const Case*> rows = rows_of(camp, m);
    if (rows.empty()) continue;
    md << "## Table " << paper_table(m, true, Quantity::MeanNetForce)
       << ": mean net contact force [N], " << model_long_title(m) << " model\n\n"
       << "| radius [µm] | distribution | cohesion | status | cohpack [N] | paper [N] | diff [N] | "
          "cohpack / paper | weight m g [N] | cohpack pair normal force [N] |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const Case* c : rows) {
      const Cells f = cells(*c, Quantity::MeanNetForce);
      const auto r = ratio(*c, Quantity::MeanNetForce);
      md << "| " << c->key.radius_um << " | " << dist_title(c->key.distribution) << " | "
         << (c->key.cohesion ? "yes" : "no") << " | " << status_cell(*c) << " | " << f.ours << " | "
         << f.paper << " | " << f.diff << " | " << (r ? fixed(*r, 2) : kDash) << " | "
         << (c->done() ? sci(c->run->weight()) : kDash) << " | "
         << (c->done() && c->run->pair_normal_force_mean ? sci(*c->run->pair_normal_force_mean)
                                                         : kDash)
         << " |\n";
    }
    md << "\ncohpack: `analysis.net_contact_force.mean_magnitude` (mean |F_i| over the particles, "
          "every force but gravity); pair normal force: `analysis.contact_force.mean_normal`.\n"
       << dagger_notes(rows, {Quantity::MeanNetForce}) << "\n";
  }

  // Beyond the paper
  md << "## Beyond the paper (not in Tayeb et al.)\n\n"
     << "cohpack's own analysis of each finished bed (README, \"Analysis\"), for which the "
        "paper has no values to compare with.\n\n";
  if (done == 0) {
    md << "No case has finished yet.\n\n";
  } else {
    md << "| case";
    for (const BeyondPaperQuantity& q : kBeyondPaper) md << " | " << q.title;
    md << " |\n| ---";
    for (std::size_t k = 0; k < kBeyondPaperCount; ++k) md << " | ---";
    md << " |\n";
    for (const Case& c : camp.cases) {
      if (!c.done()) continue;
      md << "| " << c.name;
      for (std::size_t k = 0; k < kBeyondPaperCount; ++k) {
        const std::optional<double>& v = c.run->beyond_paper[k];
        md << " | " << (v ? significant(*v, kBeyondPaper[k].digits) : kDash);
      }
      md << " |\n";
    }
    md << "\nFrom summary.json: ";
    for (std::size_t k = 0; k < kBeyondPaperCount; ++k)
      md << (k ? ", " : "") << "`" << kBeyondPaper[k].key << "`";
    md << " (the same columns in `results.csv`). " << kDash
       << ": not known for that run (e.g. no contacts recorded, or no wall friction for K).\n\n";
  }

  // Figures 5-6
  md << "## Figures 5 and 6: porosity and coordination against radius\n\n"
     << "Solid lines: cohpack; dashed: the paper's tables. One colour per size distribution.\n\n";
  for (const FigureKind kind : {FigureKind::Porosity, FigureKind::Coordination}) {
    md << "### "
       << (kind == FigureKind::Porosity ? "Porosity (Figure 5)" : "Coordination number (Figure 6)")
       << "\n\n| model | with cohesion | without cohesion |\n| --- | --- | --- |\n";
    for (const NormalModel m : kModels) {
      md << "| " << model_title(m);
      for (const bool coh : {true, false})
        md << " | " << image_cell(find_figure(figs, kind, [&](const FigurePlan& f) {
          return f.model == m && f.cohesion == coh;
        }));
      md << " |\n";
    }
    md << "\n";
  }
  // Figures 7-11
  const std::vector<int> radii = campaign_radii(camp);
  md << "## Figures 7-11: radial distribution functions\n\n"
     << "g(r) against r in mean diameters, one curve per size distribution (from each run's "
        "`analysis/rdf.csv`).\n\n";
  for (const int r : radii) {
    const int fig = paper_rdf_figure(r);
    md << "### R = " << r << " µm" << (fig ? " (Figure " + std::to_string(fig) + ")" : "")
       << "\n\n| model | with cohesion | without cohesion |\n| --- | --- | --- |\n";
    for (const NormalModel m : kModels) {
      md << "| " << model_title(m);
      for (const bool coh : {true, false})
        md << " | " << image_cell(find_figure(figs, FigureKind::Rdf, [&](const FigurePlan& f) {
          return f.model == m && f.cohesion == coh && f.radius_um == r;
        }));
      md << " |\n";
    }
    md << "\n";
  }
  // Figures 12-14
  md << "## Figures 12-14: force distributions\n\n"
     << "The distribution of the per-particle net contact force |F_i| (from each run's "
        "`analysis/net_contact_force.csv`), one curve per model and cohesion. The paper shows "
        "R = 75 µm only (Figure 12 Gaussian, 13 mono-sized, 14 uniform).\n\n"
     << "| radius | mono-sized | uniform | Gaussian |\n| --- | --- | --- | --- |\n";
  for (const int r : radii) {
    md << "| " << r << " µm";
    for (const Distribution d : kDistributions)
      md << " | "
         << image_cell(find_figure(figs, FigureKind::ForceDistribution, [&](const FigurePlan& f) {
              return f.distribution == d && f.radius_um == r;
            }));
    md << " |\n";
  }
  md << "\n";

  // Runs
  md << "## Runs\n\n"
     << "| case | scene | status | stop reason | settling time [s] | simulated time [s] | steps | "
        "wall time [s] | particle-steps/s | threads | particles |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const Case& c : camp.cases) {
    if (!c.scene_file) continue;
    const RunData* r = c.run ? &*c.run : nullptr;
    const auto st = settling_time(c);
    md << "| " << c.name << " | `" << c.scene_file->string() << "` | " << status_cell(c) << " | "
       << (r ? r->stop_reason : kDash) << " | " << (st ? general(*st) : kDash) << " | "
       << (r ? general(r->sim_time) : kDash) << " | " << (r ? std::to_string(r->steps) : kDash)
       << " | " << (r ? fixed(r->wall_seconds, 1) : kDash) << " | "
       << (r ? sci(r->particle_steps_per_second) : kDash) << " | "
       << (r ? std::to_string(r->threads) : kDash) << " | "
       << (r ? std::to_string(r->particles) : kDash) << " |\n";
  }
  md << "\nSettling time: the simulated time at which the mean speed fell below settle_speed "
        "(runs stopped at t_end have none). Wall time and throughput are those summary.json "
        "records.\n\n";
  std::string notes;
  for (const Case& c : camp.cases)
    if (c.run)
      for (const std::string& n : c.run->notes) notes += "- " + c.name + ": " + n + "\n";
  if (!notes.empty()) md << "Notes on the runs:\n\n" << notes << "\n";

  md << "## Discussion\n\n"
     << "Generated from the numbers above" << (camp.complete() ? "" : " (a partial campaign)")
     << ".\n\n"
     << discussion(camp);

  md << "## Files\n\n"
     << "- `results.csv`: one row per case (ours, the paper's, the differences, run times).\n"
     << "- `figures/`: the " << figs.size() << " figures above.\n";
  return md.str();
}

}  // namespace cohpack::report
