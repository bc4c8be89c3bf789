// `cohpack report`, the writing: results.csv and REPORT.md.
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
// results.csv
// ---------------------------------------------------------------------------------------------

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
     << (camp.runs_root.empty()
             ? std::string("each scene's output folder (`out/<run.name>`)")
             : std::string("`").append(camp.runs_root.string()).append("/<run.name>`"))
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
