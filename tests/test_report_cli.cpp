// `cohpack report` end to end: two tiny finished runs made by `cohpack run`, then the report:
// results.csv rows, REPORT.md's table rows with the paper's values and the differences, the
// figures, and exit 2 on bad input.

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <string>
#include <tuple>
#include <vector>

#include <catch2/catch.hpp>

#include "report_helpers.hpp"
#include "tests/cli_helpers.hpp"

using namespace reporttest;
using cohpack::test::Result;
using cohpack::test::run_cohpack;

namespace {

// A PNG's width and height from its IHDR chunk (0, 0 if not a PNG).
std::pair<int, int> png_size(const fs::path& file) {
  const std::string s = slurp(file);
  if (s.size() < 24 || s.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || s.compare(12, 4, "IHDR") != 0)
    return {0, 0};
  const auto be32 = [&](std::size_t o) {
    return int((unsigned char)s[o]) << 24 | int((unsigned char)s[o + 1]) << 16 |
           int((unsigned char)s[o + 2]) << 8 | int((unsigned char)s[o + 3]);
  };
  return {be32(16), be32(20)};
}

std::vector<std::vector<std::string>> read_csv(const fs::path& file) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(file));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char ch : line) {
      if (ch == '"')
        quoted = !quoted;
      else if (ch == ',' && !quoted) {
        cells.push_back(cell);
        cell.clear();
      } else
        cell += ch;
    }
    cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

std::string cell(const std::vector<std::vector<std::string>>& csv, const std::string& case_name,
                 const std::string& column) {
  const auto& header = csv.at(0);
  const auto col = std::find(header.begin(), header.end(), column);
  REQUIRE(col != header.end());
  for (const auto& row : csv)
    if (!row.empty() && row[0] == case_name) return row.at(std::size_t(col - header.begin()));
  FAIL("no row " << case_name);
  return {};
}

}  // namespace

// End to end: two tiny finished runs made by `cohpack run`, then `cohpack report`.
TEST_CASE("report: cli on two tiny finished runs", "[report][cli]") {
  const fs::path d = fresh_dir("cli");
  const fs::path scenes = d / "scenes", runs = d / "runs", rep = d / "report";
  write(scenes / "hertz-coh.toml", tiny_scene("hertz-coh-mono-R075-small", "hertz", true));
  write(scenes / "hooke-nocoh.toml", tiny_scene("hooke-nocoh-mono-R075-small", "hooke", false));
  for (const char* name : {"hertz-coh-mono-R075-small", "hooke-nocoh-mono-R075-small"}) {
    const std::string scene =
        (scenes / (std::string(name).find("hertz") == 0 ? "hertz-coh.toml" : "hooke-nocoh.toml"))
            .string();
    const Result r = run_cohpack("run " + scene + " --out " + (runs / name).string());
    INFO(r.output);
    REQUIRE(r.code == 0);
  }
  const Result r =
      run_cohpack("report " + scenes.string() + " --runs " + runs.string() + " -o " + rep.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("report: 2 of 60 cases finished (a PARTIAL report)") != std::string::npos);

  // results.csv: a row per case; the two runs with our values, the paper's and the differences.
  const auto csv = read_csv(rep / "results.csv");
  REQUIRE(csv.size() == 61);
  for (const char* name : {"hertz-coh-mono-R075", "hooke-nocoh-mono-R075"}) {
    INFO(name);
    CHECK(cell(csv, name, "particles") == "30");
    const std::string status = cell(csv, name, "status");
    CHECK((status == "settled" || status == "t_end"));
    const double ours = std::stod(cell(csv, name, "porosity"));
    const double paper = std::stod(cell(csv, name, "paper_porosity"));
    CHECK(ours > 0.2);
    CHECK(ours < 1);
    CHECK(std::stod(cell(csv, name, "diff_porosity")) == Approx(ours - paper));
    CHECK(std::stod(cell(csv, name, "paper_coordination")) > 3.9);
    CHECK(std::stod(cell(csv, name, "wall_s")) > 0);
    CHECK(std::stod(cell(csv, name, "particle_steps_per_s")) > 0);
  }
  CHECK(cell(csv, "hertz-coh-mono-R075", "paper_porosity") == "0.615");
  CHECK(cell(csv, "hooke-nocoh-mono-R075", "paper_porosity") == "0.407");
  CHECK(cell(csv, "hertz-coh-mono-R075", "paper_net_force_N") == "1.91e-07");
  CHECK(cell(csv, "hertz-coh-mono-R085", "status") == "no_scene");
  CHECK(cell(csv, "hertz-coh-mono-R085", "porosity").empty());
  CHECK_FALSE(cell(csv, "hertz-coh-mono-R075", "sjkr_over_weight").empty());

  // REPORT.md: partial, the table rows with the paper's values and the differences.
  const std::string md = slurp(rep / "REPORT.md");
  CHECK(md.find("PARTIAL REPORT: 2 of 60 cases finished") != std::string::npos);
  for (const auto& [name, paper_phi, paper_z] :
       {std::tuple{"hertz-coh-mono-R075", "0.615", "4.04"},
        std::tuple{"hooke-nocoh-mono-R075", "0.407", "4.01"}}) {
    INFO(name);
    char row[256];
    const double ours = std::stod(cell(csv, name, "porosity"));
    const double z = std::stod(cell(csv, name, "coordination"));
    std::snprintf(row, sizeof row, "| %.3f | %s | %+.3f | %.2f | %s | %+.2f |", ours, paper_phi,
                  ours - std::stod(paper_phi), z, paper_z, z - std::stod(paper_z));
    CHECK(md.find(row) != std::string::npos);
  }
  CHECK(md.find("## Table 2: porosity and coordination number, Modified Gran-Hertz-History") !=
        std::string::npos);
  CHECK(md.find("## Table 7: mean net contact force [N], Gran-Hooke-History model") !=
        std::string::npos);
  CHECK(md.find("| 75 | mono-sized | no | ") != std::string::npos);
  CHECK(md.find("**No scene** in the campaign") != std::string::npos);
  CHECK(md.find("### The paper's trends, tested") != std::string::npos);
  CHECK(md.find("### Cohesive force against weight (`cohpack check`)") != std::string::npos);
  CHECK(md.find("| hertz-coh-mono-R075 | 75.00 |") != std::string::npos);
  CHECK(md.find("**Not the paper's set-up.**") != std::string::npos);

  // The figures: every one REPORT.md shows exists and is a PNG of the plot size.
  const std::vector<std::string> expected = {
      "figures/porosity-hertz-coh.png",     "figures/porosity-hooke-nocoh.png",
      "figures/coordination-hertz-coh.png", "figures/rdf-R075-hertz-coh.png",
      "figures/rdf-R075-hooke-nocoh.png",   "figures/force-R075-mono.png"};
  for (const std::string& f : expected) {
    INFO(f);
    CHECK(md.find("](" + f + ")") != std::string::npos);
    CHECK(png_size(rep / f) == std::pair{900, 640});
    CHECK(fs::file_size(rep / f) > 8000);  // a blank white chart compresses to far less
  }
  const std::regex image(R"(\]\((figures/[^)]+\.png)\))");
  int images = 0;
  for (auto it = std::sregex_iterator(md.begin(), md.end(), image); it != std::sregex_iterator();
       ++it, ++images)
    CHECK(fs::exists(rep / (*it)[1].str()));
  CHECK(images == 11);  // 8 against radius, 2 RDF, 1 force distribution

  // Bad input: exit 2 with the file named; nothing else to do.
  const Result bad = run_cohpack("report " + (d / "nowhere").string() + " -o " + rep.string());
  CHECK(bad.code == 2);
  CHECK(bad.output.find((d / "nowhere").string() + ": no such scene file or folder") !=
        std::string::npos);
  fs::remove_all(d);
}
