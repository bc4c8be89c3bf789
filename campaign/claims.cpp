// `cohpack report`, the paper's claims tested: the trend checks on our runs and on the paper's
// own tables, and the discussion generated from them.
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

}  // namespace cohpack::report
