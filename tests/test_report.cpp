// `cohpack report` (campaign/report): the paper's numbers as typed in, case matching by scene
// parameters, run status, bad input, and the trends of the discussion.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "campaign/report.hpp"
#include "report_helpers.hpp"
#include "sim/fileio.hpp"
#include "sim/run_folder.hpp"
#include "sim/text.hpp"

using namespace cohpack;
using namespace cohpack::report;
using namespace reporttest;

namespace {

// A minimal summary.json of a run folder (the keys report reads).
void fake_run(const fs::path& dir, const std::string& name, const std::string& stop,
              double porosity, double coordination) {
  nlohmann::json j;
  j["inputs"]["run"]["name"] = name;
  j["run"] = {{"stop_reason", stop}, {"stop_message", "test"}, {"steps", 100},
              {"time", 0.01},        {"wall_seconds", 2.0},    {"particle_steps_per_second", 1e5},
              {"threads", 1}};
  j["bed"] = {{"particles", 30}, {"radius_mean", 75e-6}, {"radius_std", 0.0}};
  j["analysis"]["porosity"]["bulk"] = porosity;
  j["analysis"]["coordination"]["mean"] = coordination;
  j["analysis"]["net_contact_force"]["mean_magnitude"] = 1e-7;
  write(dir / "summary.json", j.dump(2));
}

const PaperCase& paper_case(const PaperTables& t, NormalModel m, bool coh, Distribution d, int r) {
  const auto it = t.cases.find({m, coh, d, r});
  REQUIRE(it != t.cases.end());
  return it->second;
}

}  // namespace

TEST_CASE("report: the built-in paper tables hold Tables 2-7", "[report]") {
  const PaperTables t = builtin_paper_tables();
  REQUIRE(t.cases.size() == 60);
  for (const auto& [key, pc] : t.cases) {
    INFO(case_name(key));
    REQUIRE(pc.porosity);
    REQUIRE(pc.coordination);
    REQUIRE(pc.net_force);
    CHECK(pc.porosity->table == (key.cohesion ? 2 : 4) + (key.model == NormalModel::Hooke));
    CHECK(pc.net_force->table == (key.model == NormalModel::Hertz ? 6 : 7));
  }
  using D = Distribution;
  const auto H = NormalModel::Hertz, K = NormalModel::Hooke;
  CHECK(paper_case(t, H, true, D::Mono, 75).porosity->value == 0.615);
  CHECK(paper_case(t, H, true, D::Gaussian, 120).coordination->value == 5.45);
  CHECK(paper_case(t, K, true, D::Uniform, 75).coordination->value == 3.59);
  CHECK(paper_case(t, H, false, D::Uniform, 110).porosity->value == 0.421);
  CHECK(paper_case(t, K, false, D::Gaussian, 75).coordination->value == 3.60);
  CHECK(paper_case(t, H, true, D::Gaussian, 75).net_force->value == 2.20e-6);
  CHECK_FALSE(paper_case(t, H, true, D::Gaussian, 75).net_force->note.empty());
  CHECK(paper_case(t, K, false, D::Uniform, 85).net_force->value == 5.46e-7);
  CHECK(paper_case(t, K, false, D::Gaussian, 120).net_force->value == 2.48e-6);
}

// Every number against the paper's Tables 2-7 as printed (data/paper/tables-as-printed.md).
TEST_CASE("report: the paper tables match the paper, number by number", "[report]") {
  const fs::path paper = fs::path(COHPACK_SOURCE_DIR) / "data" / "paper" / "tables-as-printed.md";
  REQUIRE(fs::is_regular_file(paper));
  const PaperTables t = builtin_paper_tables();
  const std::string md = slurp(paper);
  const std::regex row_re(R"(^\| (\d+)μm \|(.*)\|\s*$)");
  const std::regex tex_re(R"(\$([0-9.]+)\\times10\^\{(-?[0-9]+)\}\$)");
  const Distribution dists[] = {Distribution::Mono, Distribution::Uniform, Distribution::Gaussian};
  int checked = 0;
  for (int table = 2; table <= 7; ++table) {
    const auto at = md.find("\nTable " + std::to_string(table) + " ");
    REQUIRE(at != std::string::npos);
    std::istringstream in(md.substr(at + 1));
    std::string line;
    int rows = 0;
    while (std::getline(in, line) && rows < 5) {
      std::smatch m;
      if (!std::regex_match(line, m, row_re)) continue;
      ++rows;
      const int r = std::stoi(m[1]);
      std::vector<std::string> cells;
      std::istringstream cs(m[2].str());
      for (std::string c; std::getline(cs, c, '|');) cells.push_back(c);
      REQUIRE(cells.size() == 6);
      const NormalModel model =
          table == 2 || table == 4 || table == 6 ? NormalModel::Hertz : NormalModel::Hooke;
      for (int k = 0; k < 6; ++k) {
        std::string text = cells[std::size_t(k)];
        std::smatch tm;
        if (std::regex_search(text, tm, tex_re)) text = tm[1].str() + "e" + tm[2].str();
        const double printed = std::stod(text);
        const Distribution d = dists[k % 3];
        double typed = 0;
        if (table <= 5) {
          const PaperCase& pc = paper_case(t, model, table <= 3, d, r);
          typed = k < 3 ? pc.porosity->value : pc.coordination->value;
        } else {
          typed = paper_case(t, model, k < 3, d, r).net_force->value;
        }
        INFO("Table " << table << ", " << r << " um, column " << k);
        CHECK(typed == printed);
        ++checked;
      }
    }
    CHECK(rows == 5);
  }
  CHECK(checked == 180);
}

TEST_CASE("report: bad paper-table CSVs name the line, column, value and expectation", "[report]") {
  const std::string header =
      "table,model,cohesion,distribution,radius_um,quantity,value,unit,note\n";
  const auto error_of = [&](const std::string& row) {
    try {
      parse_paper_tables("# comment\n" + header + row, "t.csv");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(error_of("2,hertzz,coh,mono,75,porosity,0.6,-,\n") ==
        "t.csv:3: model = 'hertzz': expected hertz or hooke");
  CHECK(error_of("2,hertz,coh,mono,75,porosity,0.6,N,\n") ==
        "t.csv:3: unit = 'N': expected '-' for porosity");
  CHECK(error_of("3,hertz,coh,mono,75,porosity,0.6,-,\n") ==
        "t.csv:3: table = '3': expected table 2 for porosity of hertz coh");
  CHECK(error_of("2,hertz,coh,mono,75,porosity,1.6,-,\n") ==
        "t.csv:3: value = '1.6': expected a porosity in (0, 1)");
  CHECK(error_of("2,hertz,coh,mono,75,porosity,0.6,-,\n2,hertz,coh,mono,75,porosity,0.6,-,\n") ==
        "t.csv:4: porosity of hertz-coh-mono-R075 given twice");
  CHECK(error_of("6,hooke,nocoh,gaussian,75,mean_net_force,2e-7,N,\n") ==
        "t.csv:3: table = '6': expected table 7 for mean_net_force of hooke nocoh");
  try {
    parse_paper_tables("table,model\n", "t.csv");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("t.csv:1: header 'table,model'") == 0);
  }
  // A note may hold commas.
  const PaperTables t =
      parse_paper_tables(header + "7,hooke,coh,uniform,85,mean_net_force,4.94e-7,N,a, b\n", "t");
  CHECK(t.cases.begin()->second.net_force->note == "a, b");
}

TEST_CASE("report: cases are matched by the scene's parameters, not its name", "[report]") {
  const fs::path d = fresh_dir("keys");
  const Scene paper =
      load_scene(fs::path(COHPACK_SOURCE_DIR) / "scenes/paper/hooke-coh-gaussian-R110.toml");
  const CaseKey k = case_key(paper);
  CHECK(k.model == NormalModel::Hooke);
  CHECK(k.cohesion);
  CHECK(k.distribution == Distribution::Gaussian);
  CHECK(k.radius_um == 110);
  CHECK(case_name(k) == "hooke-coh-gaussian-R110");
  const Scene small = load_scene(write(d / "whatever.toml", tiny_scene("x-small", "hertz", false)));
  CHECK(case_name(case_key(small)) == "hertz-nocoh-mono-R075");
  fs::remove_all(d);
}

TEST_CASE("report: run status and partial campaigns", "[report]") {
  const fs::path d = fresh_dir("status");
  const fs::path scenes = d / "scenes", runs = d / "runs";
  write(scenes / "a.toml", tiny_scene("a-small", "hertz", true));   // settled
  write(scenes / "b.toml", tiny_scene("b-small", "hertz", false));  // interrupted
  write(scenes / "c.toml", tiny_scene("c-small", "hooke", true));   // no summary yet
  write(scenes / "e.toml", tiny_scene("e-small", "hooke", false));  // another run's folder
  fake_run(runs / "a-small", "a-small", "settled", 0.5, 4.5);
  fake_run(runs / "b-small", "b-small", "interrupted", 0.5, 4.5);
  fs::create_directories(runs / "c-small");
  fake_run(runs / "e-small", "someone-else", "settled", 0.5, 4.5);
  Campaign c = collect({scenes}, runs, builtin_paper_tables());
  REQUIRE(c.cases.size() == 60);
  CHECK(c.find({NormalModel::Hertz, true, Distribution::Mono, 75})->status == CaseStatus::Settled);
  CHECK(c.find({NormalModel::Hertz, false, Distribution::Mono, 75})->status ==
        CaseStatus::Interrupted);
  CHECK(c.find({NormalModel::Hooke, true, Distribution::Mono, 75})->status ==
        CaseStatus::Incomplete);
  CHECK(c.find({NormalModel::Hooke, false, Distribution::Mono, 75})->status == CaseStatus::Foreign);
  CHECK(c.find({NormalModel::Hooke, false, Distribution::Mono, 85})->status == CaseStatus::NoScene);
  CHECK(c.finished_count() == 1);
  CHECK_FALSE(c.complete());
  const Case& a = *c.find({NormalModel::Hertz, true, Distribution::Mono, 75});
  CHECK(a.run->porosity_bulk == 0.5);
  REQUIRE(a.cohesion_ratios);
  CHECK(*a.cohesion_ratios->sjkr_over_weight > 0);
  CHECK(*a.cohesion_ratios->vdw_over_weight > 1);  // van der Waals at contact beats the weight

  const std::string md = markdown(c, figure_plans(c));
  CHECK(md.find("PARTIAL REPORT: 1 of 60 cases finished") != std::string::npos);
  CHECK(md.find("| 75 | mono-sized | settled | 0.500 | 0.615 | -0.115 | 4.50 | 4.04 | +0.46 |") !=
        std::string::npos);
  CHECK(md.find("**Unfinished** (interrupted, failed, or no summary.json yet): "
                "hertz-nocoh-mono-R075 (`b-small`), hooke-coh-mono-R075 (`c-small`)") !=
        std::string::npos);
  CHECK(md.find("**Missing** (the folder holds another run): hooke-nocoh-mono-R075 (`e-small`)") !=
        std::string::npos);
  // The interrupted run's numbers are not compared.
  CHECK(md.find("| 75 | mono-sized | **unfinished** (interrupted) | — | 0.454 | — |") !=
        std::string::npos);

  // No run folder at all: everything missing, still a report.
  fs::create_directories(d / "empty");
  const Campaign none = collect({scenes}, d / "empty", {});
  CHECK(none.cases.size() == 4);  // no paper tables given: only the scenes
  CHECK(none.count(CaseStatus::Missing) == 4);
  fs::remove_all(d);
}

TEST_CASE("report: a summary.json outdated by a later run in the folder is not compared",
          "[report]") {
  const fs::path d = fresh_dir("outdated");
  write(d / "scenes/a.toml", tiny_scene("a-small", "hertz", true));
  const fs::path run = d / "runs/a-small";
  fake_run(run, "a-small", "settled", 0.5, 4.5);
  nlohmann::json j = nlohmann::json::parse(slurp(run / "summary.json"));
  j["run"]["run_id"] = "run-1";
  write(run / "summary.json", j.dump(2));
  const CaseKey key{NormalModel::Hertz, true, Distribution::Mono, 75};
  write(run / "scene.toml", scene_copy("run-1", ""));
  CHECK(collect({d / "scenes"}, d / "runs", {}).find(key)->status == CaseStatus::Settled);
  write(run / "scene.toml", scene_copy("run-2", ""));  // a re-run started, and stopped early
  const Campaign c = collect({d / "scenes"}, d / "runs", {});
  const Case& a = *c.find(key);
  CHECK(a.status == CaseStatus::Incomplete);
  CHECK(a.status_detail.find("is of an earlier run (run id run-1)") != std::string::npos);
  CHECK(a.status_detail.find("(run id run-2) has not finished") != std::string::npos);
  CHECK_FALSE(a.run.has_value());
  fs::remove_all(d);
}

TEST_CASE("report: bad input names the file, the key and the value", "[report]") {
  const fs::path d = fresh_dir("bad");
  write(d / "scenes/a.toml", tiny_scene("a", "hertz", true));
  write(d / "runs/a/summary.json", "{ not json");
  CHECK_THROWS_WITH(collect({d / "scenes"}, d / "runs", {}),
                    Catch::Contains((d / "runs/a/summary.json").string() + ": not valid JSON"));
  write(d / "runs/a/summary.json",
        R"({"inputs": {"run": {"name": "a"}}, "run": {"stop_reason": "settled", "time": "soon"}})");
  CHECK_THROWS_WITH(
      collect({d / "scenes"}, d / "runs", {}),
      (d / "runs/a/summary.json").string() + ": run.time = \"soon\": expected a number (or null)");
  CHECK_THROWS_WITH(collect({d / "nowhere"}, {}, {}),
                    (d / "nowhere").string() + ": no such scene file or folder");
  CHECK_THROWS_WITH(collect({d / "scenes"}, d / "no-runs", {}),
                    "--runs " + (d / "no-runs").string() + ": no such folder");
  write(d / "scenes/b.toml", tiny_scene("b", "hertz", true));
  fs::remove_all(d / "runs");
  fs::create_directories(d / "runs");
  CHECK_THROWS_WITH(collect({d / "scenes"}, d / "runs", {}),
                    Catch::Contains("are the same case (hertz-coh-mono-R075"));
  fs::remove_all(d);
}

TEST_CASE("report: the trends are tested on our data and on the paper's", "[report]") {
  // A synthetic complete set at two radii for Hertz with and without cohesion.
  Campaign c;
  const auto add = [&](bool coh, Distribution d, int r, double phi, double z) {
    Case k;
    k.key = {NormalModel::Hertz, coh, d, r};
    k.name = case_name(k.key);
    k.status = CaseStatus::Settled;
    k.run.emplace();
    k.run->porosity_bulk = phi;
    k.run->coordination_mean = z;
    c.cases.push_back(k);
  };
  for (const bool coh : {true, false})
    for (const int r : {75, 120}) {
      const double shift = (coh ? 0.1 : 0.0) - (r == 120 ? 0.05 : 0.0);
      add(coh, Distribution::Mono, r, 0.40 + shift, 5.0 + r / 100.0);
      add(coh, Distribution::Uniform, r, 0.42 + shift, 4.8 + r / 100.0);
      add(coh, Distribution::Gaussian, r, 0.44 + shift, 4.6 + r / 100.0);
    }
  const std::vector<TrendCheck> t = trend_checks(c);
  const auto find = [&](const std::string& start) -> const TrendCheck& {
    for (const TrendCheck& x : t)
      if (x.claim.rfind(start, 0) == 0) return x;
    FAIL("no claim " << start);
    return t.front();
  };
  CHECK(find("Gaussian beds are the loosest").ours_holds == 4);
  CHECK(find("Gaussian beds are the loosest").ours_of == 4);
  CHECK(find("Coordination is lowest for Gaussian").ours_holds == 4);
  CHECK(find("Coordination rises with the radius").ours_holds == 6);
  CHECK(find("Porosity falls as the radius grows, with cohesion").ours_holds == 3);
  CHECK(find("Cohesion makes the bed looser").ours_holds == 6);
  CHECK(find("Cohesion does not change the coordination").ours_holds == 6);
  CHECK(find("Hertz and Hooke give alike porosities").ours_of == 0);  // no Hooke cases
  CHECK(verdict(4, 4) == Verdict::Holds);
  CHECK(verdict(2, 4) == Verdict::Partly);
  CHECK(verdict(1, 4) == Verdict::DoesNotHold);
  CHECK(verdict(0, 0) == Verdict::NoData);
}

TEST_CASE("report: Hertz and Hooke cases are paired by cohesion, distribution and radius",
          "[report]") {
  Campaign c;
  const auto add = [&](NormalModel m, bool coh, int r, double phi) {
    Case k;
    k.key = {m, coh, Distribution::Mono, r};
    k.name = case_name(k.key);
    k.status = CaseStatus::Settled;
    k.run.emplace();
    k.run->porosity_bulk = phi;
    c.cases.push_back(k);
  };
  add(NormalModel::Hertz, true, 75, 0.50);
  add(NormalModel::Hooke, true, 75, 0.50 + 0.5 * kPorosityAlike);  // alike
  add(NormalModel::Hertz, true, 120, 0.45);
  add(NormalModel::Hooke, true, 120, 0.45 + 3 * kPorosityAlike);  // not alike
  add(NormalModel::Hertz, false, 75, 0.40);                       // no Hooke partner
  add(NormalModel::Hooke, false, 120, 0.40);                      // no Hertz partner
  for (const TrendCheck& t : trend_checks(c))
    if (t.claim.rfind("Hertz and Hooke give alike porosities", 0) == 0) {
      CHECK(t.ours_of == 2);
      CHECK(t.ours_holds == 1);
      return;
    }
  FAIL("no Hertz-Hooke porosity claim");
}

TEST_CASE("report: the quantities past the paper come from summary.json, labelled as such",
          "[report]") {
  const fs::path d = fresh_dir("beyond");
  const fs::path scenes = d / "scenes", runs = d / "runs";
  write(scenes / "a.toml", tiny_scene("a-small", "hertz", true));   // settled
  write(scenes / "b.toml", tiny_scene("b-small", "hertz", false));  // interrupted
  fake_run(runs / "a-small", "a-small", "settled", 0.5, 4.5);
  fake_run(runs / "b-small", "b-small", "interrupted", 0.5, 4.5);
  // Every quantity but the last two in the settled run, each with its own value; all in the other.
  const auto with_values = [&](const fs::path& dir, std::size_t count) {
    nlohmann::json j = nlohmann::json::parse(slurp(dir / "summary.json"));
    for (std::size_t k = 0; k < count; ++k) {
      std::string pointer = std::string("/").append(kBeyondPaper[k].key);
      std::replace(pointer.begin(), pointer.end(), '.', '/');
      j[nlohmann::json::json_pointer(pointer)] = 0.125 * double(k + 1);
    }
    write(dir / "summary.json", j.dump(2));
  };
  with_values(runs / "a-small", kBeyondPaperCount - 2);
  with_values(runs / "b-small", kBeyondPaperCount);
  const Campaign c = collect({scenes}, runs, builtin_paper_tables());
  const Case& a = *c.find({NormalModel::Hertz, true, Distribution::Mono, 75});
  for (std::size_t k = 0; k < kBeyondPaperCount; ++k) {
    INFO(kBeyondPaper[k].key);
    if (k + 2 < kBeyondPaperCount)
      CHECK(a.run->beyond_paper[k] == 0.125 * double(k + 1));
    else
      CHECK_FALSE(a.run->beyond_paper[k]);
  }

  write_results_csv(c, d / "results.csv");
  std::istringstream csv(slurp(d / "results.csv"));
  std::string header, line;
  std::getline(csv, header);
  for (const BeyondPaperQuantity& q : kBeyondPaper)
    CHECK(header.find(std::string(",").append(q.column)) != std::string::npos);
  std::map<std::string, std::string> row_of;
  while (std::getline(csv, line)) row_of[line.substr(0, line.find(','))] = line;
  // The settled case ends with its values (the missing ones empty); the unfinished one with none.
  std::string tail;
  for (std::size_t k = 0; k < kBeyondPaperCount; ++k) {
    tail.push_back(',');
    if (k + 2 < kBeyondPaperCount) tail.append(shortest(0.125 * double(k + 1)));
  }
  CHECK(row_of.at("hertz-coh-mono-R075").size() > tail.size());
  CHECK(row_of.at("hertz-coh-mono-R075")
            .substr(row_of.at("hertz-coh-mono-R075").size() - tail.size()) == tail);
  const std::string& b = row_of.at("hertz-nocoh-mono-R075");
  CHECK(b.substr(b.size() - kBeyondPaperCount) == std::string(kBeyondPaperCount, ','));

  const std::string md = markdown(c, figure_plans(c));
  const std::size_t at = md.find("## Beyond the paper (not in Tayeb et al.)");
  REQUIRE(at != std::string::npos);
  const std::string section = md.substr(at, md.find("\n## ", at + 1) - at);
  CHECK(section.find("| case | local solid fraction (Voronoi), mean | its std |") !=
        std::string::npos);
  CHECK(section.find("| hertz-coh-mono-R075 | 0.1250 | 0.250 | 0.375 |") != std::string::npos);
  CHECK(section.find("hertz-nocoh-mono-R075") == std::string::npos);  // not finished
  CHECK(section.find(" | — | — |\n") != std::string::npos);           // the two not recorded
  fs::remove_all(d);
}
