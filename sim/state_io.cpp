#include "sim/state_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "sim/fileio.hpp"
#include "sim/memory.hpp"
#include "sim/text.hpp"

namespace cohpack {

State read_state_csv(const std::filesystem::path& path, double density) {
  require_data_file(path, "the state file");
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot read the state file");
  const std::string file = path.string();
  std::string line;
  if (!std::getline(in, line)) throw InputError(file + ":1: empty state file");
  // A UTF-8 byte order mark (as spreadsheets write) is not part of the first column's name.
  if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
  const std::vector<std::string> header = split_csv(line);
  std::map<std::string, std::size_t> col;
  for (std::size_t c = 0; c < header.size(); ++c) {
    // Unnamed columns (a trailing comma) are ignored; a named one must be unambiguous.
    const auto [it, inserted] = col.emplace(header[c], c);
    if (!inserted && !header[c].empty())
      throw InputError(file + ":1: the column '" + header[c] + "' appears twice (columns " +
                       std::to_string(it->second + 1) + " and " + std::to_string(c + 1) +
                       "): expected each column once");
  }
  for (const char* required : {"id", "x", "y", "z", "radius"})
    if (!col.count(required))
      throw InputError(file + ":1: header lacks the column '" + required +
                       "': expected id,x,y,z,radius[,vx,vy,vz,wx,wy,wz,fx,fy,fz]");
  const auto optional_triplet = [&](const char* a, const char* b, const char* c) {
    const bool all = col.count(a) && col.count(b) && col.count(c);
    const bool any = col.count(a) || col.count(b) || col.count(c);
    if (any && !all)
      throw InputError(file + ":1: columns " + a + "," + b + "," + c + " must be given together");
    return all;
  };
  const bool has_v = optional_triplet("vx", "vy", "vz");
  const bool has_w = optional_triplet("wx", "wy", "wz");
  const bool has_f = optional_triplet("fx", "fy", "fz");

  State s;
  std::map<std::int64_t, int> id_line;  // id -> the line that gave it
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = split_csv(line);
    const std::string where = file + ":" + std::to_string(lineno) + ": ";
    if (cells.size() < header.size())
      throw InputError(where + std::to_string(cells.size()) + " columns, expected " +
                       std::to_string(header.size()));
    // "column NAME (N) = 'TEXT'": the column by name and number, the value as written.
    const auto bad = [&](const char* name, const std::string& expected) {
      const std::size_t c = col.at(name);
      return InputError(where + "column " + name + " (" + std::to_string(c + 1) + ") = '" +
                        cells[c] + "': expected " + expected);
    };
    const auto num = [&](const char* name) {
      const std::string& text = cells[col.at(name)];
      double value = 0;
      const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (ec != std::errc() || p != text.data() + text.size() || !std::isfinite(value))
        throw bad(name, "a finite number");
      return value;
    };
    const double R = num("radius");
    if (!(R > 0)) throw bad("radius", "a number > 0");
    // Ids are integers, read as such (a double would round 2^63 - 1 and overflow on 1e300).
    const std::string& id_text = cells[col.at("id")];
    std::int64_t id = -1;
    const auto [p, ec] = std::from_chars(id_text.data(), id_text.data() + id_text.size(), id);
    if (ec != std::errc() || p != id_text.data() + id_text.size() || id < 0)
      throw bad("id", "an integer in [0, " +
                          std::to_string(std::numeric_limits<std::int64_t>::max()) + "]");
    if (const auto [it, inserted] = id_line.emplace(id, lineno); !inserted)
      throw bad("id", "a unique id: line " + std::to_string(it->second) + " has the same id");
    s.add(id, Vec3(num("x"), num("y"), num("z")), R, density);
    const std::size_t i = s.size() - 1;
    if (has_v) s.v[i] = Vec3(num("vx"), num("vy"), num("vz"));
    if (has_w) s.w[i] = Vec3(num("wx"), num("wy"), num("wz"));
    if (has_f) s.f[i] = Vec3(num("fx"), num("fy"), num("fz"));
  }
  if (s.size() == 0) throw InputError(file + ": the state file has no particle rows");
  return s;
}

void write_state_csv(const std::filesystem::path& path, const State& s) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << "id,x,y,z,radius,vx,vy,vz,wx,wy,wz,fx,fy,fz\n";
    char buf[64];
    const auto put = [&](double v) {
      std::snprintf(buf, sizeof buf, ",%.17g", v);
      out << buf;
    };
    // In id order: the solver may keep the particles in another (spatial) order.
    std::vector<std::size_t> rows(s.size());
    for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = i;
    std::stable_sort(rows.begin(), rows.end(),
                     [&](std::size_t a, std::size_t b) { return s.id[a] < s.id[b]; });
    for (const std::size_t i : rows) {
      out << s.id[i];
      for (int a = 0; a < 3; ++a) put(s.x[i][a]);
      put(s.R[i]);
      for (int a = 0; a < 3; ++a) put(s.v[i][a]);
      for (int a = 0; a < 3; ++a) put(s.w[i][a]);
      for (int a = 0; a < 3; ++a) put(s.f[i][a]);
      out << '\n';
    }
  });
}

}  // namespace cohpack
