// Scene files: parse a TOML text with toml++, apply --set overrides, validate every key against the
// schema and fill the typed Scene. Every user error is a SceneError naming file:line, key, the
// value as written and what was expected.
#include "sim/scene.hpp"

#include "sim/fileio.hpp"
#include "sim/run.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

namespace cohpack {

const char* to_string(Distribution d) {
  switch (d) {
    case Distribution::Mono:
      return "mono";
    case Distribution::Uniform:
      return "uniform";
    case Distribution::Gaussian:
      return "gaussian";
  }
  return "?";
}

const char* to_string(NormalModel m) {
  switch (m) {
    case NormalModel::Hertz:
      return "hertz";
    case NormalModel::Hooke:
      return "hooke";
  }
  return "?";
}

const char* to_string(Cohesion c) {
  switch (c) {
    case Cohesion::None:
      return "none";
    case Cohesion::Sjkr:
      return "sjkr";
  }
  return "?";
}

const char* to_string(Rolling r) {
  switch (r) {
    case Rolling::None:
      return "none";
    case Rolling::Cdt:
      return "cdt";
  }
  return "?";
}

const char* to_string(VtkEncoding e) {
  switch (e) {
    case VtkEncoding::Inline:
      return "inline";
    case VtkEncoding::RawAppended:
      return "raw-appended";
  }
  return "?";
}

namespace {

// "FILE:LINE: KEY = VALUE: EXPECTED"; ":LINE" omitted for line 0, " = VALUE" for an empty value
// (missing key) and "KEY: " for an empty key (unreadable file, TOML syntax error, bad --set).
std::string scene_error_message(const std::string& file, int line, const std::string& key,
                                const std::string& value, const std::string& expected) {
  std::string m = file;
  if (line > 0) m += ":" + std::to_string(line);
  m += ": ";
  if (!key.empty()) {
    m += key;
    if (!value.empty()) m += " = " + value;
    m += ": ";
  }
  m += expected;
  return m;
}

}  // namespace

SceneError::SceneError(std::string file_, int line_, std::string key_, std::string value_,
                       std::string expected_)
    : std::runtime_error(scene_error_message(file_, line_, key_, value_, expected_)),
      file(std::move(file_)),
      key(std::move(key_)),
      value(std::move(value_)),
      expected(std::move(expected_)),
      line(line_) {}

namespace {

constexpr std::string_view kMissing = "missing required key";

// The schema: sections and their keys, in the order the resolved scene is written.
struct SectionSchema {
  std::string_view name;
  std::vector<std::string_view> keys;
};

const std::vector<SectionSchema>& schema() {
  static const std::vector<SectionSchema> s = {
      {"run",
       {"name", "dt", "t_end", "settle_speed", "settle_check_every", "seed", "threads", "skin",
        "max_overlap"}},
      {"box", {"lx", "ly", "lz", "initial_porosity"}},
      {"particles",
       {"count", "distribution", "radius", "width", "sigma", "truncate", "initial_state"}},
      {"material",
       {"density", "youngs_modulus", "poisson_ratio", "restitution", "friction",
        "rolling_friction"}},
      {"contact",
       {"model", "characteristic_velocity", "cohesion", "cohesion_energy_density", "van_der_waals",
        "hamaker", "h_min", "vdw_cutoff", "rolling"}},
      {"walls", {"cohesion", "van_der_waals"}},
      {"gravity", {"g"}},
      {"output",
       {"dir", "every", "frames", "contacts", "snapshots", "plots", "color_by", "render_every",
        "views", "image_width", "image_height", "checkpoint_every", "vtk_encoding"}},
  };
  return s;
}

const SectionSchema* find_section(std::string_view name) {
  for (const auto& s : schema())
    if (s.name == name) return &s;
  return nullptr;
}

bool has_key(const SectionSchema& s, std::string_view key) {
  return std::find(s.keys.begin(), s.keys.end(), key) != s.keys.end();
}

template <class Range>
std::string join(const Range& items, std::string_view quote = "") {
  std::string out;
  for (const auto& item : items) {
    if (!out.empty()) out += ", ";
    out += quote;
    out += item;
    out += quote;
  }
  return out;
}

std::string unknown_section_phrase() {
  std::vector<std::string_view> names;
  for (const auto& s : schema()) names.push_back(s.name);
  return "unknown key: expected one of " + join(names);
}

std::string unknown_key_phrase(const SectionSchema& s) {
  return "unknown key: expected one of " + join(s.keys);
}

std::string trim(std::string_view s) {
  const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && ws(s.front())) s.remove_prefix(1);
  while (!s.empty() && ws(s.back())) s.remove_suffix(1);
  return std::string(s);
}

// Shortest text that reads back as the same double (for messages: 3, 7.5e-05).
std::string short_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  return std::string(buf.data(), res.ptr);
}

// The same, always recognisable as a TOML float (3.0).
std::string format_double(double x) {
  std::string s = short_number(x);
  if (s.find_first_of(".eEni") == std::string::npos) s += ".0";
  return s;
}

// A count in messages, to 6 significant digits (1e+20, 1.23457e+15; 20).
std::string step_phrase(double n) {
  if (std::isnan(n)) return "nan";
  if (std::isinf(n)) return n > 0 ? "inf" : "-inf";
  std::array<char, 64> buf{};
  std::snprintf(buf.data(), buf.size(), "%.6g", n);
  return buf.data();
}

// One TOML value on one line: floats in shortest round-trip form, strings as basic strings.
std::string format_node(const toml::node& n) {
  if (const auto* f = n.as_floating_point()) return format_double(f->get());
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + format_node(*a->get(i));
    return out + "]";
  }
  if (const auto* t = n.as_table()) {
    std::string out = "{";
    bool first = true;
    for (const auto& [k, v] : *t) {
      out += (first ? " " : ", ") + std::string(k.str()) + " = " + format_node(v);
      first = false;
    }
    return out + (first ? "}" : " }");
  }
  std::ostringstream os;
  os << toml::toml_formatter{n, toml::format_flags::allow_unicode_strings};
  return os.str();
}

// Byte offset in `line` of the 1-based codepoint column `col` (toml++ counts codepoints).
std::size_t column_offset(std::string_view line, std::size_t col) {
  std::size_t cp = 0;
  for (std::size_t i = 0; i < line.size(); ++i) {
    if ((static_cast<unsigned char>(line[i]) & 0xC0) != 0x80) {
      ++cp;
      if (cp == col) return i;
    }
  }
  return line.size();
}

struct Context {
  std::string file;                              // scene path as given, for messages
  std::filesystem::path base_dir;                // folder relative paths in the file refer to
  std::vector<std::string_view> lines;           // the scene text, for values as written
  std::map<std::string, std::string> overrides;  // "section.key" -> value text given to --set

  int line_of(const toml::node* n) const {
    if (!n) return 0;
    return static_cast<int>(n->source().begin.line);
  }

  // The value as written in the scene file (falls back to a formatted value when it spans lines).
  std::string written(const toml::node& n) const {
    if (n.is_table()) return "";
    const auto& src = n.source();
    if (src.begin.line > 0 && src.begin.line == src.end.line && src.begin.line <= lines.size()) {
      const std::string_view line = lines[src.begin.line - 1];
      const std::size_t b = column_offset(line, src.begin.column);
      const std::size_t e = column_offset(line, src.end.column);
      if (b < e) return trim(line.substr(b, e - b));
    }
    return format_node(n);
  }

  bool overridden(const std::string& key) const { return overrides.count(key) != 0; }

  // An error about a key that is present (in the file or given by --set).
  [[noreturn]] void fail(const std::string& key, const toml::node& n,
                         const std::string& expected) const {
    if (auto it = overrides.find(key); it != overrides.end())
      throw SceneError("--set", 0, key, it->second, expected);
    throw SceneError(file, line_of(&n), key, written(n), expected);
  }
};

struct Check {
  std::string phrase;
  std::function<bool(double)> ok;
};

const Check kPositive{"a number > 0", [](double x) { return x > 0; }};
const Check kNonNegative{"a number >= 0", [](double x) { return x >= 0; }};

// Reads and checks the keys of one section; `table` is null when the section is absent.
class Section {
 public:
  Section(const Context& ctx, const toml::table& root, std::string_view name)
      : ctx_(ctx), schema_(*find_section(name)), name_(name) {
    const toml::node* n = root.get(name);
    if (!n) return;
    table_ = n->as_table();
    if (!table_) ctx_.fail(name_, *n, "a table ([" + name_ + "])");
    // Unknown keys: report the first one in the file.
    const toml::node* bad = nullptr;
    std::string bad_key;
    for (const auto& [k, v] : *table_) {
      if (has_key(schema_, k.str())) continue;
      if (!bad || ctx_.line_of(&v) < ctx_.line_of(bad)) {
        bad = &v;
        bad_key = std::string(k.str());
      }
    }
    if (bad) ctx_.fail(full(bad_key), *bad, unknown_key_phrase(schema_));
  }

  std::string full(std::string_view key) const { return name_ + "." + std::string(key); }
  const toml::node* get(std::string_view key) const { return table_ ? table_->get(key) : nullptr; }
  bool present(std::string_view key) const { return get(key) != nullptr; }

  [[noreturn]] void fail(std::string_view key, const std::string& expected) const {
    ctx_.fail(full(key), *get(key), expected);
  }

  [[noreturn]] void missing(std::string_view key, std::string_view expected = kMissing) const {
    throw SceneError(ctx_.file, ctx_.line_of(table_), full(key), "", std::string(expected));
  }

  template <class T>
  T required(std::string_view key, std::optional<T> v) const {
    if (!v) missing(key);
    return *v;
  }

  std::optional<double> number(std::string_view key, const Check& check) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    double x = 0;
    if (const auto* f = n->as_floating_point())
      x = f->get();
    else if (const auto* i = n->as_integer())
      x = static_cast<double>(i->get());
    else
      fail(key, check.phrase);
    if (!std::isfinite(x) || !check.ok(x)) fail(key, check.phrase);
    return x;
  }

  // An integer in [lo, hi]; floats (even whole ones) are rejected.
  std::optional<std::int64_t> integer(
      std::string_view key, std::int64_t lo,
      std::int64_t hi = std::numeric_limits<std::int64_t>::max()) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    // Limits of the C++ type (hi >= INT_MAX) are only mentioned when exceeded.
    const std::string range =
        "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    const std::string phrase = hi >= INT_MAX ? "an integer >= " + std::to_string(lo) : range;
    const auto* i = n->as_integer();
    if (!i) fail(key, phrase);
    const std::int64_t v = i->get();
    if (v < lo) fail(key, phrase);
    if (v > hi) fail(key, range);
    return v;
  }

  std::optional<bool> boolean(std::string_view key) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    const auto* b = n->as_boolean();
    if (!b) fail(key, "true or false");
    return b->get();
  }

  std::optional<std::string> string(std::string_view key, const std::string& phrase,
                                    const std::function<bool(const std::string&)>& ok) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    const auto* s = n->as_string();
    if (!s || !ok(s->get())) fail(key, phrase);
    return s->get();
  }

  template <class E>
  std::optional<E> enumeration(std::string_view key,
                               std::initializer_list<std::pair<std::string_view, E>> names) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    std::vector<std::string_view> list;
    for (const auto& [s, e] : names) list.push_back(s);
    const std::string phrase = "one of " + join(list, "\"");
    const auto* s = n->as_string();
    if (!s) fail(key, phrase);
    for (const auto& [name, e] : names)
      if (s->get() == name) return e;
    fail(key, phrase);
  }

 private:
  const Context& ctx_;
  const SectionSchema& schema_;
  std::string name_;
  const toml::table* table_ = nullptr;
};

bool valid_run_name(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
           c == '_' || c == '-';
  });
}

bool bare_key(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

// Apply one "section.key=value" override to the parsed table.
void apply_override(toml::table& root, const std::string& spec, Context& ctx) {
  const std::string malformed =
      "malformed override \"" + spec + "\": expected section.key=value (value in TOML)";
  const std::size_t eq = spec.find('=');
  if (eq == std::string::npos) throw SceneError("--set", 0, "", "", malformed);
  const std::string lhs = trim(std::string_view(spec).substr(0, eq));
  const std::string value = trim(std::string_view(spec).substr(eq + 1));
  const std::size_t dot = lhs.find('.');
  if (dot == std::string::npos || lhs.find('.', dot + 1) != std::string::npos)
    throw SceneError("--set", 0, "", "", malformed);
  const std::string section = lhs.substr(0, dot), key = lhs.substr(dot + 1);
  if (!bare_key(section) || !bare_key(key)) throw SceneError("--set", 0, "", "", malformed);
  if (value.empty()) throw SceneError("--set", 0, lhs, "", "a TOML value after '='");

  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value, std::string_view{"--set"});
  } catch (const toml::parse_error& e) {
    throw SceneError("--set", 0, lhs, value,
                     "a TOML value (strings need double quotes): " + std::string(e.description()));
  }
  if (parsed.size() != 1 || !parsed.get("v"))
    throw SceneError("--set", 0, lhs, value, "a single TOML value");

  const SectionSchema* s = find_section(section);
  if (!s) throw SceneError("--set", 0, lhs, value, unknown_section_phrase());
  if (!has_key(*s, key)) throw SceneError("--set", 0, lhs, value, unknown_key_phrase(*s));

  toml::node* existing = root.get(section);
  if (!existing) {
    root.insert_or_assign(section, toml::table{});
    existing = root.get(section);
  }
  toml::table* table = existing->as_table();
  if (!table) ctx.fail(section, *existing, "a table ([" + section + "])");
  table->insert_or_assign(key, std::move(*parsed.get("v")));
  ctx.overrides[lhs] = value;
}

Vec3 read_gravity(const Section& sec) {
  const toml::node* n = sec.get("g");
  if (!n) return Vec3(0, 0, -9.81);
  const std::string phrase = "an array of 3 numbers [gx, gy, gz]";
  const auto* a = n->as_array();
  if (!a || a->size() != 3) sec.fail("g", phrase);
  Vec3 g;
  for (std::size_t i = 0; i < 3; ++i) {
    const toml::node& e = *a->get(i);
    if (const auto* f = e.as_floating_point())
      g[static_cast<Eigen::Index>(i)] = f->get();
    else if (const auto* k = e.as_integer())
      g[static_cast<Eigen::Index>(i)] = static_cast<double>(k->get());
    else
      sec.fail("g", phrase);
    if (!std::isfinite(g[static_cast<Eigen::Index>(i)])) sec.fail("g", phrase);
  }
  return g;
}

std::vector<std::string> read_views(const Section& sec) {
  const toml::node* n = sec.get("views");
  if (!n) return {"iso"};
  const std::string phrase =
      "an array of strings, each one of \"iso\", \"front\", \"top\", \"cut\"";
  const auto* a = n->as_array();
  if (!a) sec.fail("views", phrase);
  std::vector<std::string> views;
  for (const auto& e : *a) {
    const auto* s = e.as_string();
    if (!s || (s->get() != "iso" && s->get() != "front" && s->get() != "top" && s->get() != "cut"))
      sec.fail("views", phrase);
    views.push_back(s->get());
  }
  return views;
}

// ---- resolved scene -------------------------------------------------------------------------

toml::table resolved_table(const Scene& sc) {
  toml::table t;
  toml::table run{{"name", sc.run.name},
                  {"dt", sc.run.dt},
                  {"t_end", sc.run.t_end},
                  {"settle_speed", sc.run.settle_speed},
                  {"settle_check_every", sc.run.settle_check_every},
                  {"seed", static_cast<std::int64_t>(sc.run.seed)},
                  {"threads", sc.run.threads},
                  {"max_overlap", sc.run.max_overlap}};
  if (sc.run.skin) run.insert_or_assign("skin", *sc.run.skin);
  t.insert_or_assign("run", std::move(run));

  toml::table box{{"lx", sc.box.lx}, {"ly", sc.box.ly}};
  if (sc.box.lz) box.insert_or_assign("lz", *sc.box.lz);
  if (sc.box.initial_porosity) box.insert_or_assign("initial_porosity", *sc.box.initial_porosity);
  t.insert_or_assign("box", std::move(box));

  const auto& p = sc.particles;
  toml::table particles{{"distribution", to_string(p.distribution)}};
  if (p.count > 0) particles.insert_or_assign("count", p.count);
  if (p.radius > 0) particles.insert_or_assign("radius", p.radius);
  if (p.distribution == Distribution::Uniform || p.width != 0)
    particles.insert_or_assign("width", p.width);
  if (p.distribution == Distribution::Gaussian || p.sigma != 0)
    particles.insert_or_assign("sigma", p.sigma);
  if (p.distribution == Distribution::Gaussian || p.truncate != 3)
    particles.insert_or_assign("truncate", p.truncate);
  if (p.initial_state) particles.insert_or_assign("initial_state", p.initial_state->string());
  t.insert_or_assign("particles", std::move(particles));

  const auto& m = sc.material;
  t.insert_or_assign("material", toml::table{{"density", m.density},
                                             {"youngs_modulus", m.youngs_modulus},
                                             {"poisson_ratio", m.poisson_ratio},
                                             {"restitution", m.restitution},
                                             {"friction", m.friction},
                                             {"rolling_friction", m.rolling_friction}});

  const auto& c = sc.contact;
  toml::table contact{{"model", to_string(c.model)},
                      {"characteristic_velocity", c.characteristic_velocity},
                      {"cohesion", to_string(c.cohesion)},
                      {"van_der_waals", c.van_der_waals},
                      {"h_min", c.h_min},
                      {"vdw_cutoff", c.vdw_cutoff},
                      {"rolling", to_string(c.rolling)}};
  if (c.cohesion == Cohesion::Sjkr || c.cohesion_energy_density != 0)
    contact.insert_or_assign("cohesion_energy_density", c.cohesion_energy_density);
  if (c.van_der_waals || c.hamaker != 0) contact.insert_or_assign("hamaker", c.hamaker);
  t.insert_or_assign("contact", std::move(contact));

  t.insert_or_assign("walls", toml::table{{"cohesion", sc.walls.cohesion},
                                          {"van_der_waals", sc.walls.van_der_waals}});
  t.insert_or_assign(
      "gravity", toml::table{{"g", toml::array{sc.gravity.x(), sc.gravity.y(), sc.gravity.z()}}});

  const auto& o = sc.output;
  toml::array views;
  for (const auto& v : o.views) views.push_back(v);
  toml::table output{{"every", o.every},
                     {"frames", o.frames},
                     {"contacts", o.contacts},
                     {"snapshots", o.snapshots},
                     {"plots", o.plots},
                     {"color_by", o.color_by},
                     {"render_every", o.render_every},
                     {"views", std::move(views)},
                     {"image_width", o.image_width},
                     {"image_height", o.image_height},
                     {"checkpoint_every", o.checkpoint_every},
                     {"vtk_encoding", to_string(o.vtk_encoding)}};
  if (o.dir) output.insert_or_assign("dir", *o.dir);
  t.insert_or_assign("output", std::move(output));
  return t;
}

// Written in schema order (toml++ tables iterate alphabetically) with shortest round-trip floats
// (this toml++ build prints 0.006 as 0.0060000000000000001).
std::string stream_resolved(const toml::table& t, const Scene& sc,
                            const std::vector<std::string>& overrides) {
  std::string out =
      "# cohpack resolved scene: every default filled in\n# from: " + sc.file.string();
  for (const auto& o : overrides) {
    std::string line = o;
    std::replace(line.begin(), line.end(), '\n', ' ');
    out += "\n# --set " + line;
  }
  out += "\n";
  for (const auto& s : schema()) {
    const toml::table* sec = t.get_as<toml::table>(s.name);
    if (!sec) continue;
    out += "\n[" + std::string(s.name) + "]\n";
    for (const auto& k : s.keys)
      if (const toml::node* n = sec->get(k)) out += std::string(k) + " = " + format_node(*n) + "\n";
  }
  return out;
}

}  // namespace

// ---- loading --------------------------------------------------------------------------------

Scene parse_scene(const std::string& text, const std::filesystem::path& file,
                  const std::vector<std::string>& overrides) {
  Context ctx;
  ctx.file = file.string();
  ctx.base_dir = file.parent_path();
  for (std::size_t pos = 0; pos <= text.size();) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    std::string_view line(text.data() + pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ctx.lines.push_back(line);
    pos = nl + 1;
  }

  toml::table root;
  try {
    root = toml::parse(text, std::string_view{ctx.file});
  } catch (const toml::parse_error& e) {
    throw SceneError(ctx.file, static_cast<int>(e.source().begin.line), "", "",
                     std::string(e.description()));
  }
  for (const auto& o : overrides) apply_override(root, o, ctx);

  // Unknown sections (and keys at the top level): report the first one in the file.
  {
    const toml::node* bad = nullptr;
    std::string bad_key;
    for (const auto& [k, v] : root) {
      if (find_section(k.str())) continue;
      if (!bad || ctx.line_of(&v) < ctx.line_of(bad)) {
        bad = &v;
        bad_key = std::string(k.str());
      }
    }
    if (bad) ctx.fail(bad_key, *bad, unknown_section_phrase());
  }

  Scene sc;
  sc.file = file;

  {  // [run]
    const Section s(ctx, root, "run");
    sc.run.name = s.required("name", s.string("name",
                                              "a non-empty string of letters, digits, '.', '_', "
                                              "'-' (it names the output folder)",
                                              valid_run_name));
    sc.run.dt = s.required("dt", s.number("dt", kPositive));
    sc.run.t_end = s.required("t_end", s.number("t_end", kPositive));
    // The run takes t_end / dt steps (rounded, sim/run.hpp step_count): at least one, and a count
    // an int64 and a double hold exactly (at most kMaxSteps).
    if (sc.run.t_end < sc.run.dt)
      s.fail("t_end", "a number >= run.dt (" + short_number(sc.run.dt) +
                          " s): a run takes at least one step");
    if (!step_count(sc.run.t_end, sc.run.dt))
      s.fail("t_end", "a number of at most " + step_phrase(double(kMaxSteps)) +
                          " steps of run.dt = " + short_number(sc.run.dt) +
                          " s (t_end / dt = " + step_phrase(sc.run.t_end / sc.run.dt) + " steps)");
    sc.run.settle_speed = s.number("settle_speed", kNonNegative).value_or(0.0);
    sc.run.settle_check_every = s.integer("settle_check_every", 1).value_or(1000);
    sc.run.seed = static_cast<std::uint64_t>(s.integer("seed", 0).value_or(1));
    sc.run.threads = static_cast<int>(s.integer("threads", 1, INT_MAX).value_or(1));
    sc.run.skin = s.number("skin", kPositive);
    sc.run.max_overlap =
        s.number("max_overlap", {"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; }})
            .value_or(0.05);
  }

  const Section particles(ctx, root, "particles");
  const bool from_state = particles.present("initial_state");

  {  // [box]
    const Section s(ctx, root, "box");
    sc.box.lx = s.required("lx", s.number("lx", kPositive));
    sc.box.ly = s.required("ly", s.number("ly", kPositive));
    sc.box.lz = s.number("lz", kPositive);
    sc.box.initial_porosity = s.number(
        "initial_porosity", {"a number in (0, 1)", [](double x) { return x > 0 && x < 1; }});
    if (sc.box.lz && sc.box.initial_porosity && ctx.overridden("box.lz") &&
        !ctx.overridden("box.initial_porosity"))
      s.fail("lz", "not allowed together with box.initial_porosity: give exactly one of them");
    if (sc.box.lz && sc.box.initial_porosity)
      s.fail("initial_porosity", "not allowed together with box.lz: give exactly one of them");
    if (!sc.box.lz && !sc.box.initial_porosity)
      s.missing("lz", "missing required key (give box.lz or box.initial_porosity)");
  }

  {  // [particles]
    const Section& s = particles;
    auto& p = sc.particles;
    const auto count = s.integer("count", 1, INT_MAX);
    if (!count && !from_state) s.missing("count");
    p.count = static_cast<int>(count.value_or(0));
    p.distribution =
        s.enumeration<Distribution>("distribution", {{"mono", Distribution::Mono},
                                                     {"uniform", Distribution::Uniform},
                                                     {"gaussian", Distribution::Gaussian}})
            .value_or(Distribution::Mono);
    const auto radius = s.number("radius", kPositive);
    if (!radius && !from_state) s.missing("radius");
    p.radius = radius.value_or(0.0);

    const auto width = s.number("width", kNonNegative);
    if (p.distribution == Distribution::Uniform && !width && !from_state)
      s.missing("width", "missing required key (distribution \"uniform\")");
    p.width = width.value_or(0.0);
    if (width && radius && !(p.width < 2 * p.radius))
      s.fail("width",
             "a number >= 0 and < 2 x particles.radius (" + short_number(2 * p.radius) + ")");

    const auto sigma = s.number("sigma", kNonNegative);
    if (p.distribution == Distribution::Gaussian && !sigma && !from_state)
      s.missing("sigma", "missing required key (distribution \"gaussian\")");
    p.sigma = sigma.value_or(0.0);
    p.truncate = s.number("truncate", kPositive).value_or(3.0);
    if (p.distribution == Distribution::Gaussian && sigma && radius &&
        !(p.radius - p.truncate * p.sigma > 0))
      s.fail("sigma",
             "a number >= 0 with particles.radius - particles.truncate x sigma > 0 (radius " +
                 short_number(p.radius) + ", truncate " + short_number(p.truncate) + ")");

    if (const auto path = s.string("initial_state", "a path to an existing file",
                                   [](const std::string& v) { return !v.empty(); })) {
      // Paths in the scene file are relative to its folder; a --set path to the working directory.
      std::filesystem::path fp(*path);
      if (!ctx.overridden(s.full("initial_state"))) fp = ctx.base_dir / fp;
      std::error_code ec;
      std::filesystem::path abs = std::filesystem::absolute(fp, ec);
      if (ec) abs = fp;
      abs = abs.lexically_normal();
      if (!std::filesystem::is_regular_file(abs, ec))
        s.fail("initial_state", "a path to an existing file (not found: " + abs.string() + ")");
      p.initial_state = abs;
    }
  }

  {  // [material]
    const Section s(ctx, root, "material");
    auto& m = sc.material;
    m.density = s.required("density", s.number("density", kPositive));
    m.youngs_modulus = s.required("youngs_modulus", s.number("youngs_modulus", kPositive));
    m.poisson_ratio = s.required(
        "poisson_ratio", s.number("poisson_ratio", {"a number in [0, 0.5)",
                                                    [](double x) { return x >= 0 && x < 0.5; }}));
    m.restitution = s.required(
        "restitution",
        s.number("restitution", {"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; }}));
    m.friction = s.required("friction", s.number("friction", kNonNegative));
    m.rolling_friction = s.number("rolling_friction", kNonNegative).value_or(0.0);
  }

  {  // [contact]
    const Section s(ctx, root, "contact");
    auto& c = sc.contact;
    c.model = s.required(
        "model", s.enumeration<NormalModel>(
                     "model", {{"hertz", NormalModel::Hertz}, {"hooke", NormalModel::Hooke}}));
    c.characteristic_velocity = s.number("characteristic_velocity", kPositive).value_or(1.0);
    c.cohesion =
        s.enumeration<Cohesion>("cohesion", {{"none", Cohesion::None}, {"sjkr", Cohesion::Sjkr}})
            .value_or(Cohesion::None);
    const auto k = s.number("cohesion_energy_density", kNonNegative);
    if (c.cohesion == Cohesion::Sjkr && !k)
      s.missing("cohesion_energy_density", "missing required key (cohesion \"sjkr\")");
    c.cohesion_energy_density = k.value_or(0.0);
    c.van_der_waals = s.boolean("van_der_waals").value_or(false);
    const auto hamaker = s.number("hamaker", kPositive);
    if (c.van_der_waals && !hamaker)
      s.missing("hamaker", "missing required key (van_der_waals = true)");
    c.hamaker = hamaker.value_or(0.0);
    const auto h_min = s.number("h_min", kPositive);
    c.h_min = h_min.value_or(1e-10);
    const auto cutoff = s.number("vdw_cutoff", kPositive);
    c.vdw_cutoff = cutoff.value_or(1e-6);
    if (!(c.vdw_cutoff > c.h_min)) {
      if (cutoff) s.fail("vdw_cutoff", "a number > contact.h_min (" + short_number(c.h_min) + ")");
      s.fail("h_min", "a number > 0 and < contact.vdw_cutoff (" + short_number(c.vdw_cutoff) + ")");
    }
    c.rolling = s.enumeration<Rolling>("rolling", {{"none", Rolling::None}, {"cdt", Rolling::Cdt}})
                    .value_or(Rolling::None);
  }

  {  // [walls]
    const Section s(ctx, root, "walls");
    sc.walls.cohesion = s.boolean("cohesion").value_or(true);
    sc.walls.van_der_waals = s.boolean("van_der_waals").value_or(false);
  }

  {  // [gravity]
    const Section s(ctx, root, "gravity");
    sc.gravity = read_gravity(s);
  }

  {  // [output]
    const Section s(ctx, root, "output");
    auto& o = sc.output;
    o.dir = s.string("dir", "a non-empty string (a folder path)",
                     [](const std::string& v) { return !v.empty(); });
    o.every = s.number("every", kNonNegative).value_or(0.0);
    if (o.every > 0) {
      // A frame every round(every / dt) steps (at least 1), counted in an int with the first and
      // the final frame.
      const auto frame_steps = step_count(o.every, sc.run.dt);
      if (!frame_steps)
        s.fail("every", "a number >= 0 of at most " + step_phrase(double(kMaxSteps)) +
                            " steps of run.dt = " + short_number(sc.run.dt) +
                            " s (every / dt = " + step_phrase(o.every / sc.run.dt) + " steps)");
      const std::int64_t last_step = *step_count(sc.run.t_end, sc.run.dt);
      const std::int64_t frames = (last_step - 1) / std::max<std::int64_t>(1, *frame_steps) + 2;
      if (frames > INT_MAX)
        s.fail("every", "a number >= 0 giving at most " + std::to_string(INT_MAX) +
                            " frames to run.t_end = " + short_number(sc.run.t_end) + " s (here " +
                            std::to_string(frames) + " frames)");
    }
    o.frames = s.boolean("frames").value_or(true);
    o.contacts = s.boolean("contacts").value_or(true);
    o.snapshots = s.boolean("snapshots").value_or(true);
    o.plots = s.boolean("plots").value_or(true);
    o.color_by = s.string("color_by", "a non-empty string", [](const std::string& v) {
                    return !v.empty();
                  }).value_or("pressure");
    o.render_every = static_cast<int>(s.integer("render_every", 0, INT_MAX).value_or(0));
    o.views = read_views(s);
    o.image_width = static_cast<int>(s.integer("image_width", 16, 8192).value_or(1200));
    o.image_height = static_cast<int>(s.integer("image_height", 16, 8192).value_or(900));
    o.checkpoint_every = s.number("checkpoint_every", kNonNegative).value_or(600.0);
    o.vtk_encoding =
        s.enumeration<VtkEncoding>("vtk_encoding", {{"inline", VtkEncoding::Inline},
                                                    {"raw-appended", VtkEncoding::RawAppended}})
            .value_or(VtkEncoding::Inline);
  }

  sc.resolved_toml = stream_resolved(resolved_table(sc), sc, overrides);
  return sc;
}

Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec))
    throw SceneError(file.string(), 0, "", "", "cannot read scene file: no such file");
  if (std::filesystem::is_directory(file, ec))
    throw SceneError(file.string(), 0, "", "", "cannot read scene file: it is a directory");
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw SceneError(file.string(), 0, "", "",
                     std::string("cannot read scene file: ") + std::strerror(errno));
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw SceneError(file.string(), 0, "", "", "cannot read scene file: read error");
  return parse_scene(buf.str(), file, overrides);
}

std::vector<std::filesystem::path> scene_files(const std::vector<std::filesystem::path>& inputs) {
  std::vector<std::filesystem::path> files;
  for (const std::filesystem::path& in : inputs) {
    if (std::filesystem::is_directory(in)) {
      std::vector<std::filesystem::path> here;
      for (const auto& e : std::filesystem::directory_iterator(in))
        if (e.is_regular_file() && e.path().extension() == ".toml") here.push_back(e.path());
      if (here.empty()) throw InputError(in.string() + ": no scene files (*.toml) in this folder");
      std::sort(here.begin(), here.end());
      files.insert(files.end(), here.begin(), here.end());
    } else if (std::filesystem::is_regular_file(in)) {
      files.push_back(in);
    } else {
      throw InputError(in.string() + ": no such scene file or folder");
    }
  }
  if (files.empty()) throw InputError("no scenes given: expected scene folders or .toml files");
  return files;
}

}  // namespace cohpack
