#pragma once
// Internal to campaign/'s report: number formatting, the paper's set-up, names of models and
// distributions, CSV fields, and our and the paper's value of a case, shared by collect.cpp,
// figures.cpp, claims.cpp and write.cpp. Not part of the report's API (campaign/report.hpp).
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "campaign/report.hpp"
#include "sim/fileio.hpp"

namespace cohpack::report::detail {

namespace fs = std::filesystem;

inline constexpr std::array<Distribution, 3> kDistributions = {
    Distribution::Mono, Distribution::Uniform, Distribution::Gaussian};
inline constexpr std::array<NormalModel, 2> kModels = {NormalModel::Hertz, NormalModel::Hooke};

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
inline constexpr PaperSetup kPaper{};

inline std::string printf_string(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

inline std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
inline std::string signed_fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*f", digits, v);
  return buf;
}
inline std::string sci(double v, int digits = 3) {  // significant digits
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  return buf;
}
inline std::string significant(double v, int digits) {  // trailing zeros kept: 0.1250, 44.8, 139
  char buf[64];
  std::snprintf(buf, sizeof buf, "%#.*g", digits, v);
  std::string s = buf;
  if (!s.empty() && s.back() == '.') s.pop_back();  // %#g keeps the point of "139."
  return s;
}
inline std::string signed_sci(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*e", digits - 1, v);
  return buf;
}
inline std::string general(double v, int digits = 4) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}
inline std::string count_of(std::size_t n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}
inline std::string percent(double fraction) {
  return printf_string("%.0f%%", 100.0 * fraction);
}

inline const char* model_title(NormalModel m) {
  return m == NormalModel::Hertz ? "Hertz" : "Hooke";
}
inline const char* model_long_title(NormalModel m) {
  return m == NormalModel::Hertz ? "Modified Gran-Hertz-History" : "Gran-Hooke-History";
}
inline const char* cohesion_title(bool coh) {
  return coh ? "with cohesion" : "without cohesion";
}
inline const char* cohesion_tag(bool coh) {
  return coh ? "coh" : "nocoh";
}
inline const char* dist_title(Distribution d) {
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
inline int dist_index(Distribution d) {
  return d == Distribution::Mono ? 0 : d == Distribution::Uniform ? 1 : 2;
}

// The paper's table of a (model, cohesion) pair and of a quantity.
inline int paper_table(NormalModel m, bool coh, Quantity q) {
  if (q == Quantity::MeanNetForce) return m == NormalModel::Hertz ? 6 : 7;
  if (coh) return m == NormalModel::Hertz ? 2 : 3;
  return m == NormalModel::Hertz ? 4 : 5;
}

inline bool parse_double(const std::string& text, double& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return errno == 0 && end == text.c_str() + text.size() && std::isfinite(out);
}

inline std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot be read");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A CSV field, quoted when it holds a comma, a quote or a line break.
inline std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}
inline std::string csv_number(const std::optional<double>& v) {
  if (!v) return {};
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", *v);
  return buf;
}

// Our value of a quantity, for a finished case only.
inline std::optional<double> ours(const Case& c, Quantity q) {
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
inline std::optional<double> paper_value(const Case& c, Quantity q) {
  const std::optional<PaperValue>& v = q == Quantity::Porosity       ? c.paper.porosity
                                       : q == Quantity::Coordination ? c.paper.coordination
                                                                     : c.paper.net_force;
  return v ? std::optional<double>(v->value) : std::nullopt;
}
inline std::optional<double> difference(const Case& c, Quantity q) {
  const auto a = ours(c, q), b = paper_value(c, q);
  return a && b ? std::optional<double>(*a - *b) : std::nullopt;
}
inline std::optional<double> ratio(const Case& c, Quantity q) {
  const auto a = ours(c, q), b = paper_value(c, q);
  return a && b && *b != 0 ? std::optional<double>(*a / *b) : std::nullopt;
}
inline std::optional<double> settling_time(const Case& c) {
  return c.run && c.status == CaseStatus::Settled ? std::optional<double>(c.run->sim_time)
                                                  : std::nullopt;
}

inline std::vector<int> campaign_radii(const Campaign& camp) {
  std::set<int> r;
  for (const Case& c : camp.cases) r.insert(c.key.radius_um);
  return {r.begin(), r.end()};
}

// The paper's figure of the RDF at a radius (Figures 7-11), 0 if none.
inline int paper_rdf_figure(int radius_um) {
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

}  // namespace cohpack::report::detail
