// `cohpack report`, the figure plans: what each of the paper's Figures 5-14 shows from our runs
// (data only; viz/report_figures draws them).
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
// Figures
// ---------------------------------------------------------------------------------------------

namespace {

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

}  // namespace cohpack::report
