// Scene files: parse a TOML text with toml++, apply --set overrides, validate every key against the
// schema and fill the typed Scene. Every user error is a SceneError naming file:line, key, the
// value as written and what was expected.
#include "sim/scene.hpp"

#include "sim/fileio.hpp"
#include "sim/frame_arrays.hpp"
#include "sim/input_file.hpp"
#include "sim/steps.hpp"
#include "sim/text.hpp"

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
#include <type_traits>
#include <utility>

namespace cohpack {

namespace {
template <class E, std::size_t N>
const char* name_of(const std::array<EnumName<E>, N>& names, E value) {
  for (const auto& n : names)
    if (n.value == value) return n.name.data();  // string literals: NUL-terminated
  return "?";
}
}  // namespace

const char* to_string(Distribution d) {
  return name_of(kDistributionNames, d);
}
const char* to_string(NormalModel m) {
  return name_of(kNormalModelNames, m);
}
const char* to_string(Cohesion c) {
  return name_of(kCohesionNames, c);
}
const char* to_string(Rolling r) {
  return name_of(kRollingNames, r);
}
const char* to_string(VtkEncoding e) {
  return name_of(kVtkEncodingNames, e);
}
const char* to_string(View v) {
  return name_of(kViewNames, v);
}

std::optional<View> parse_view(std::string_view name) {
  for (const auto& n : kViewNames)
    if (n.name == name) return n.value;
  return std::nullopt;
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
    // A value of 100k characters is shown by its start and its length.
    constexpr std::size_t kShown = 80;
    if (value.size() > kShown)
      m +=
          " = " + value.substr(0, kShown) + "... (" + std::to_string(value.size()) + " characters)";
    else if (!value.empty())
      m += " = " + value;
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

class Section;

// One scene key, defined once: its name, how it is read (parsed, checked and stored in the Scene;
// an absent key keeps the Scene's default) and how it is written into the resolved scene.
struct KeyDef {
  std::string_view name;
  std::function<void(const Section&, std::string_view key, Scene&)> read;
  std::function<void(const Scene&, std::string_view key, toml::table&)> write;
};

// A section: its keys in the order they are read and written, and the checks across its keys,
// run once they are all read (a section may rely on the sections before it).
struct SectionDef {
  std::string_view name;
  std::vector<KeyDef> keys;
  std::function<void(const Section&, Scene&)> check;
};

const std::vector<SectionDef>& schema();

const SectionDef* find_section(std::string_view name) {
  for (const auto& s : schema())
    if (s.name == name) return &s;
  return nullptr;
}

bool has_key(const SectionDef& s, std::string_view key) {
  return std::any_of(s.keys.begin(), s.keys.end(), [&](const KeyDef& k) { return k.name == key; });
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

template <class E, std::size_t N>
std::string one_of(const std::array<EnumName<E>, N>& names) {
  std::vector<std::string_view> list;
  for (const auto& n : names) list.push_back(n.name);
  return "one of " + join(list, "\"");
}

std::string unknown_section_phrase() {
  std::vector<std::string_view> names;
  for (const auto& s : schema()) names.push_back(s.name);
  return "unknown key: expected one of " + join(names);
}

std::string unknown_key_phrase(const SectionDef& s) {
  std::vector<std::string_view> names;
  for (const auto& k : s.keys) names.push_back(k.name);
  return "unknown key: expected one of " + join(names);
}

// The shortest form, always recognisable as a TOML float (3.0).
std::string toml_float(double x) {
  std::string s = shortest(x);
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
  if (const auto* f = n.as_floating_point()) return toml_float(f->get());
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
  Section(const Context& ctx, const toml::table& root, const SectionDef& def)
      : ctx_(ctx), schema_(def), name_(def.name) {
    const toml::node* n = root.get(def.name);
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

  const Context& context() const { return ctx_; }
  std::string full(std::string_view key) const { return name_ + "." + std::string(key); }
  const toml::node* get(std::string_view key) const { return table_ ? table_->get(key) : nullptr; }
  bool present(std::string_view key) const { return get(key) != nullptr; }

  [[noreturn]] void fail(std::string_view key, const std::string& expected) const {
    ctx_.fail(full(key), *get(key), expected);
  }

  [[noreturn]] void missing(std::string_view key, std::string_view expected = kMissing) const {
    throw SceneError(ctx_.file, ctx_.line_of(table_), full(key), "", std::string(expected));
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

  template <class E, std::size_t N>
  std::optional<E> enumeration(std::string_view key,
                               const std::array<EnumName<E>, N>& names) const {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    const auto* s = n->as_string();
    if (!s) fail(key, one_of(names));
    for (const auto& [name, e] : names)
      if (s->get() == name) return e;
    fail(key, one_of(names));
  }

 private:
  const Context& ctx_;
  const SectionDef& schema_;
  std::string name_;
  const toml::table* table_ = nullptr;
};

// The longest run.name, and the longest output.dir and folder name in it: the run's files go
// inside that folder (frames/particles_000000.vtp, their .NAME.tmpPID temporaries), so the
// path, and each name in it, must leave room below the system's PATH_MAX (4096) and NAME_MAX
// (255) for them.
constexpr std::size_t kMaxRunName = 200, kMaxDirPath = 3900;

bool valid_run_name(const std::string& s) {
  if (s.empty() || s == "." || s == ".." || s.size() > kMaxRunName) return false;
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

  const SectionDef* s = find_section(section);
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

// ---- the keys -------------------------------------------------------------------------------

enum class Need { Optional, Required };

template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};

// A value of the Scene into the resolved scene's table (an empty optional is left out).
template <class T>
void put(toml::table& t, std::string_view key, const T& v) {
  if constexpr (IsOptional<T>::value) {
    if (v) put(t, key, *v);
  } else if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, double> ||
                       std::is_same_v<T, std::string>) {
    t.insert_or_assign(key, v);
  } else if constexpr (std::is_integral_v<T>) {
    t.insert_or_assign(key, static_cast<std::int64_t>(v));
  } else if constexpr (std::is_enum_v<T>) {
    t.insert_or_assign(key, std::string(to_string(v)));
  } else {
    static_assert(std::is_same_v<T, std::filesystem::path>, "no TOML form for this type");
    t.insert_or_assign(key, v.string());
  }
}

// The key builders take the Scene field as a generic accessor, so one lambda serves the reader
// (Scene&) and the writer (const Scene&): [](auto& sc) -> auto& { return sc.run.dt; }.
template <class Field>
auto writer(Field field) {
  return [=](const Scene& sc, std::string_view key, toml::table& t) { put(t, key, field(sc)); };
}

template <class Field>
void store(Field field, Scene& sc, const Section& s, std::string_view key, auto value, Need need) {
  if (!value && need == Need::Required) s.missing(key);
  using T = std::remove_reference_t<decltype(field(sc))>;
  if (value) {
    if constexpr (IsOptional<T>::value)
      field(sc) = static_cast<typename T::value_type>(*value);
    else
      field(sc) = static_cast<T>(*value);
  }
}

template <class Field>
KeyDef number_key(std::string_view name, Field field, Check check, Need need = Need::Optional) {
  return {name,
          [=](const Section& s, std::string_view key, Scene& sc) {
            store(field, sc, s, key, s.number(key, check), need);
          },
          writer(field)};
}

template <class Field>
KeyDef integer_key(std::string_view name, Field field, std::int64_t lo,
                   std::int64_t hi = std::numeric_limits<std::int64_t>::max()) {
  return {name,
          [=](const Section& s, std::string_view key, Scene& sc) {
            store(field, sc, s, key, s.integer(key, lo, hi), Need::Optional);
          },
          writer(field)};
}

template <class Field>
KeyDef bool_key(std::string_view name, Field field) {
  return {name,
          [=](const Section& s, std::string_view key, Scene& sc) {
            store(field, sc, s, key, s.boolean(key), Need::Optional);
          },
          writer(field)};
}

template <class Field, class E, std::size_t N>
KeyDef enum_key(std::string_view name, Field field, const std::array<EnumName<E>, N>& names,
                Need need = Need::Optional) {
  return {name,
          [=](const Section& s, std::string_view key, Scene& sc) {
            store(field, sc, s, key, s.enumeration(key, names), need);
          },
          writer(field)};
}

template <class Field>
KeyDef string_key(std::string_view name, Field field, std::string phrase,
                  std::function<bool(const std::string&)> ok, Need need = Need::Optional) {
  return {name,
          [=](const Section& s, std::string_view key, Scene& sc) {
            store(field, sc, s, key, s.string(key, phrase, ok), need);
          },
          writer(field)};
}

// The key written into the resolved scene only when `when` holds (values that mean nothing for
// the scene's choices, e.g. a Gaussian sigma for a mono bed, are left out unless set).
KeyDef only_when(KeyDef k, std::function<bool(const Scene&)> when) {
  auto write = std::move(k.write);
  k.write = [write = std::move(write), when = std::move(when)](
                const Scene& sc, std::string_view key, toml::table& t) {
    if (when(sc)) write(sc, key, t);
  };
  return k;
}

KeyDef gravity_key() {
  return {"g",
          [](const Section& s, std::string_view key, Scene& sc) {
            const toml::node* n = s.get(key);
            if (!n) return;
            const std::string phrase = "an array of 3 numbers [gx, gy, gz]";
            const auto* a = n->as_array();
            if (!a || a->size() != 3) s.fail(key, phrase);
            for (std::size_t i = 0; i < 3; ++i) {
              const toml::node& e = *a->get(i);
              double g = 0;
              if (const auto* f = e.as_floating_point())
                g = f->get();
              else if (const auto* k = e.as_integer())
                g = static_cast<double>(k->get());
              else
                s.fail(key, phrase);
              if (!std::isfinite(g)) s.fail(key, phrase);
              sc.gravity[static_cast<Eigen::Index>(i)] = g;
            }
          },
          [](const Scene& sc, std::string_view key, toml::table& t) {
            t.insert_or_assign(key, toml::array{sc.gravity.x(), sc.gravity.y(), sc.gravity.z()});
          }};
}

KeyDef views_key() {
  return {"views",
          [](const Section& s, std::string_view key, Scene& sc) {
            const toml::node* n = s.get(key);
            if (!n) return;
            const std::string phrase = "an array of strings, each " + one_of(kViewNames);
            const auto* a = n->as_array();
            if (!a) s.fail(key, phrase);
            if (a->empty())
              s.fail(key, phrase + ", at least one (output.snapshots = false turns images off)");
            std::vector<View> views;
            for (const auto& e : *a) {
              const auto* str = e.as_string();
              const std::optional<View> v = str ? parse_view(str->get()) : std::nullopt;
              if (!v) s.fail(key, phrase);
              views.push_back(*v);
            }
            sc.output.views = std::move(views);
          },
          [](const Scene& sc, std::string_view key, toml::table& t) {
            toml::array views;
            for (const View v : sc.output.views) views.push_back(std::string(to_string(v)));
            t.insert_or_assign(key, std::move(views));
          }};
}

// Paths in the scene file are relative to its folder; a --set path to the working directory.
KeyDef initial_state_key() {
  return {"initial_state",
          [](const Section& s, std::string_view key, Scene& sc) {
            const auto path = s.string(key, "a path to an existing file",
                                       [](const std::string& v) { return !v.empty(); });
            if (!path) return;
            std::filesystem::path fp(*path);
            if (!s.context().overridden(s.full(key))) fp = s.context().base_dir / fp;
            std::error_code ec;
            std::filesystem::path abs = std::filesystem::absolute(fp, ec);
            if (ec) abs = fp;
            abs = abs.lexically_normal();
            // Only a regular file: a FIFO would block the read, a device never end (the size
            // limit of a data file is checked when it is read).
            if (const std::string why = unreadable_input(abs, UINTMAX_MAX); !why.empty())
              s.fail(key, "a path to an existing file (" +
                              (why == "no such file" ? "not found: " + abs.string()
                                                     : abs.string() + ": " + why) +
                              ")");
            sc.particles.initial_state = abs;
          },
          writer([](auto& sc) -> auto& { return sc.particles.initial_state; })};
}

// ---- cross-key checks -----------------------------------------------------------------------

void check_run(const Section& s, Scene& sc) {
  // The run takes t_end / dt steps (rounded, sim/run.hpp step_count): at least one, and a count
  // an int64 and a double hold exactly (at most kMaxSteps).
  if (sc.run.t_end < sc.run.dt)
    s.fail("t_end",
           "a number >= run.dt (" + shortest(sc.run.dt) + " s): a run takes at least one step");
  if (!step_count(sc.run.t_end, sc.run.dt))
    s.fail("t_end", "a number of at most " + step_phrase(double(kMaxSteps)) +
                        " steps of run.dt = " + shortest(sc.run.dt) +
                        " s (t_end / dt = " + step_phrase(sc.run.t_end / sc.run.dt) + " steps)");
}

void check_box(const Section& s, Scene& sc) {
  if (sc.box.lz && sc.box.initial_porosity && s.context().overridden("box.lz") &&
      !s.context().overridden("box.initial_porosity"))
    s.fail("lz", "not allowed together with box.initial_porosity: give exactly one of them");
  if (sc.box.lz && sc.box.initial_porosity)
    s.fail("initial_porosity", "not allowed together with box.lz: give exactly one of them");
  if (!sc.box.lz && !sc.box.initial_porosity)
    s.missing("lz", "missing required key (give box.lz or box.initial_porosity)");
}

// count, radius and the width of the chosen distribution are required unless the bed is read
// from initial_state.
void check_particles(const Section& s, Scene& sc) {
  const auto& p = sc.particles;
  const bool from_state = p.initial_state.has_value();
  if (!from_state && !s.present("count")) s.missing("count");
  if (!from_state && !s.present("radius")) s.missing("radius");
  if (p.distribution == Distribution::Uniform && !s.present("width") && !from_state)
    s.missing("width", "missing required key (distribution \"uniform\")");
  if (s.present("width") && s.present("radius") && !(p.width < 2 * p.radius))
    s.fail("width", "a number >= 0 and < 2 x particles.radius (" + shortest(2 * p.radius) + ")");
  if (p.distribution == Distribution::Gaussian && !s.present("sigma") && !from_state)
    s.missing("sigma", "missing required key (distribution \"gaussian\")");
  if (p.distribution == Distribution::Gaussian && s.present("sigma") && s.present("radius") &&
      !(p.radius - p.truncate * p.sigma > 0))
    s.fail("sigma",
           "a number >= 0 with particles.radius - particles.truncate x sigma > 0 (radius " +
               shortest(p.radius) + ", truncate " + shortest(p.truncate) + ")");
}

void check_contact(const Section& s, Scene& sc) {
  const auto& c = sc.contact;
  if (c.cohesion == Cohesion::Sjkr && !s.present("cohesion_energy_density"))
    s.missing("cohesion_energy_density", "missing required key (cohesion \"sjkr\")");
  if (c.van_der_waals && !s.present("hamaker"))
    s.missing("hamaker", "missing required key (van_der_waals = true)");
  if (!(c.vdw_cutoff > c.h_min)) {
    if (s.present("vdw_cutoff"))
      s.fail("vdw_cutoff", "a number > contact.h_min (" + shortest(c.h_min) + ")");
    s.fail("h_min", "a number > 0 and < contact.vdw_cutoff (" + shortest(c.vdw_cutoff) + ")");
  }
}

void check_output(const Section& s, Scene& sc) {
  const auto& o = sc.output;
  if (!(o.every > 0)) return;
  // A frame every round(every / dt) steps (at least 1), counted in an int with the first and the
  // final frame.
  const auto frame_steps = step_count(o.every, sc.run.dt);
  if (!frame_steps)
    s.fail("every", "a number >= 0 of at most " + step_phrase(double(kMaxSteps)) +
                        " steps of run.dt = " + shortest(sc.run.dt) +
                        " s (every / dt = " + step_phrase(o.every / sc.run.dt) + " steps)");
  const std::int64_t last_step = *step_count(sc.run.t_end, sc.run.dt);
  const std::int64_t frames = (last_step - 1) / std::max<std::int64_t>(1, *frame_steps) + 2;
  if (frames > INT_MAX)
    s.fail("every", "a number >= 0 giving at most " + std::to_string(INT_MAX) +
                        " frames to run.t_end = " + shortest(sc.run.t_end) + " s (here " +
                        std::to_string(frames) + " frames)");
}

bool valid_dir_path(const std::string& v) {
  if (v.empty() || v.size() > kMaxDirPath || v.find('\0') != std::string::npos) return false;
  for (const std::filesystem::path& name : std::filesystem::path(v))
    if (name.native().size() > kMaxRunName) return false;
  return true;
}

// The schema: every key of a scene file, each defined once, in the order the resolved scene
// (OUT/scene.toml) is written. Defaults are the Scene structs' (sim/scene.hpp).
const std::vector<SectionDef>& schema() {
  using N = Need;
  const Check fraction_open{"a number in (0, 1)", [](double x) { return x > 0 && x < 1; }};
  const Check fraction_upper{"a number in (0, 1]", [](double x) { return x > 0 && x <= 1; }};
  static const std::vector<SectionDef> s = {
      {"run",
       {string_key(
            "name", [](auto& sc) -> auto& { return sc.run.name; },
            "a non-empty string of at most 200 letters, digits, '.', '_', '-' (it names the "
            "output folder)",
            valid_run_name, N::Required),
        number_key(
            "dt", [](auto& sc) -> auto& { return sc.run.dt; }, kPositive, N::Required),
        number_key(
            "t_end", [](auto& sc) -> auto& { return sc.run.t_end; }, kPositive, N::Required),
        number_key(
            "settle_speed", [](auto& sc) -> auto& { return sc.run.settle_speed; }, kNonNegative),
        integer_key(
            "settle_check_every", [](auto& sc) -> auto& { return sc.run.settle_check_every; }, 1),
        integer_key(
            "seed", [](auto& sc) -> auto& { return sc.run.seed; }, 0),
        integer_key(
            "threads", [](auto& sc) -> auto& { return sc.run.threads; }, 1, INT_MAX),
        number_key(
            "skin", [](auto& sc) -> auto& { return sc.run.skin; }, kPositive),
        number_key(
            "max_overlap", [](auto& sc) -> auto& { return sc.run.max_overlap; }, fraction_upper)},
       check_run},
      {"box",
       {number_key(
            "lx", [](auto& sc) -> auto& { return sc.box.lx; }, kPositive, N::Required),
        number_key(
            "ly", [](auto& sc) -> auto& { return sc.box.ly; }, kPositive, N::Required),
        number_key(
            "lz", [](auto& sc) -> auto& { return sc.box.lz; }, kPositive),
        number_key(
            "initial_porosity", [](auto& sc) -> auto& { return sc.box.initial_porosity; },
            fraction_open)},
       check_box},
      {"particles",
       {only_when(integer_key(
                      "count", [](auto& sc) -> auto& { return sc.particles.count; }, 1, INT_MAX),
                  [](const Scene& sc) { return sc.particles.count > 0; }),
        enum_key(
            "distribution", [](auto& sc) -> auto& { return sc.particles.distribution; },
            kDistributionNames),
        only_when(number_key(
                      "radius", [](auto& sc) -> auto& { return sc.particles.radius; }, kPositive),
                  [](const Scene& sc) { return sc.particles.radius > 0; }),
        only_when(number_key(
                      "width", [](auto& sc) -> auto& { return sc.particles.width; }, kNonNegative),
                  [](const Scene& sc) {
                    return sc.particles.distribution == Distribution::Uniform ||
                           sc.particles.width != 0;
                  }),
        only_when(number_key(
                      "sigma", [](auto& sc) -> auto& { return sc.particles.sigma; }, kNonNegative),
                  [](const Scene& sc) {
                    return sc.particles.distribution == Distribution::Gaussian ||
                           sc.particles.sigma != 0;
                  }),
        only_when(
            number_key(
                "truncate", [](auto& sc) -> auto& { return sc.particles.truncate; }, kPositive),
            [](const Scene& sc) {
              return sc.particles.distribution == Distribution::Gaussian ||
                     sc.particles.truncate != ParticlesConfig{}.truncate;
            }),
        initial_state_key()},
       check_particles},
      {"material",
       {number_key(
            "density", [](auto& sc) -> auto& { return sc.material.density; }, kPositive,
            N::Required),
        number_key(
            "youngs_modulus", [](auto& sc) -> auto& { return sc.material.youngs_modulus; },
            kPositive, N::Required),
        number_key(
            "poisson_ratio", [](auto& sc) -> auto& { return sc.material.poisson_ratio; },
            {"a number in [0, 0.5)", [](double x) { return x >= 0 && x < 0.5; }}, N::Required),
        number_key(
            "restitution", [](auto& sc) -> auto& { return sc.material.restitution; },
            fraction_upper, N::Required),
        number_key(
            "friction", [](auto& sc) -> auto& { return sc.material.friction; }, kNonNegative,
            N::Required),
        number_key(
            "rolling_friction", [](auto& sc) -> auto& { return sc.material.rolling_friction; },
            kNonNegative)},
       {}},
      {"contact",
       {enum_key(
            "model", [](auto& sc) -> auto& { return sc.contact.model; }, kNormalModelNames,
            N::Required),
        number_key(
            "characteristic_velocity",
            [](auto& sc) -> auto& { return sc.contact.characteristic_velocity; }, kPositive),
        enum_key(
            "cohesion", [](auto& sc) -> auto& { return sc.contact.cohesion; }, kCohesionNames),
        only_when(
            number_key(
                "cohesion_energy_density",
                [](auto& sc) -> auto& { return sc.contact.cohesion_energy_density; }, kNonNegative),
            [](const Scene& sc) {
              return sc.contact.cohesion == Cohesion::Sjkr ||
                     sc.contact.cohesion_energy_density != 0;
            }),
        bool_key(
            "van_der_waals", [](auto& sc) -> auto& { return sc.contact.van_der_waals; }),
        only_when(
            number_key(
                "hamaker", [](auto& sc) -> auto& { return sc.contact.hamaker; }, kPositive),
            [](const Scene& sc) { return sc.contact.van_der_waals || sc.contact.hamaker != 0; }),
        number_key(
            "h_min", [](auto& sc) -> auto& { return sc.contact.h_min; }, kPositive),
        number_key(
            "vdw_cutoff", [](auto& sc) -> auto& { return sc.contact.vdw_cutoff; }, kPositive),
        enum_key(
            "rolling", [](auto& sc) -> auto& { return sc.contact.rolling; }, kRollingNames)},
       check_contact},
      {"walls",
       {bool_key(
            "cohesion", [](auto& sc) -> auto& { return sc.walls.cohesion; }),
        bool_key(
            "van_der_waals", [](auto& sc) -> auto& { return sc.walls.van_der_waals; })},
       {}},
      {"gravity", {gravity_key()}, {}},
      {"output",
       {string_key(
            "dir", [](auto& sc) -> auto& { return sc.output.dir; },
            "a folder path of at most 3900 bytes, each name in it at most 200", valid_dir_path),
        number_key(
            "every", [](auto& sc) -> auto& { return sc.output.every; }, kNonNegative),
        bool_key(
            "frames", [](auto& sc) -> auto& { return sc.output.frames; }),
        bool_key(
            "contacts", [](auto& sc) -> auto& { return sc.output.contacts; }),
        bool_key(
            "snapshots", [](auto& sc) -> auto& { return sc.output.snapshots; }),
        bool_key(
            "plots", [](auto& sc) -> auto& { return sc.output.plots; }),
        bool_key(
            "movie", [](auto& sc) -> auto& { return sc.output.movie; }),
        bool_key(
            "ssao", [](auto& sc) -> auto& { return sc.output.ssao; }),
        string_key(
            "color_by", [](auto& sc) -> auto& { return sc.output.color_by; },
            "one of the particle frame arrays: " + particle_frame_array_names(),
            [](const std::string& v) { return find_particle_frame_array(v) != nullptr; }),
        integer_key(
            "render_every", [](auto& sc) -> auto& { return sc.output.render_every; }, 0, INT_MAX),
        views_key(),
        integer_key(
            "image_width", [](auto& sc) -> auto& { return sc.output.image_width; }, 16, 8192),
        integer_key(
            "image_height", [](auto& sc) -> auto& { return sc.output.image_height; }, 16, 8192),
        number_key(
            "checkpoint_every", [](auto& sc) -> auto& { return sc.output.checkpoint_every; },
            kNonNegative),
        enum_key(
            "vtk_encoding", [](auto& sc) -> auto& { return sc.output.vtk_encoding; },
            kVtkEncodingNames)},
       check_output},
  };
  return s;
}

// ---- resolved scene -------------------------------------------------------------------------

// Written in schema order (toml++ tables iterate alphabetically) with shortest round-trip floats
// (this toml++ build prints 0.006 as 0.0060000000000000001).
std::string resolved_scene(const Scene& sc, const std::vector<std::string>& overrides) {
  std::string out =
      "# cohpack resolved scene: every default filled in\n# from: " + sc.file.string();
  for (const auto& o : overrides) {
    std::string line = o;
    std::replace(line.begin(), line.end(), '\n', ' ');
    out += "\n# --set " + line;
  }
  out += "\n";
  for (const SectionDef& s : schema()) {
    toml::table t;
    for (const KeyDef& k : s.keys) k.write(sc, k.name, t);
    if (t.empty()) continue;
    out += "\n[" + std::string(s.name) + "]\n";
    for (const KeyDef& k : s.keys)
      if (const toml::node* n = t.get(k.name))
        out += std::string(k.name) + " = " + format_node(*n) + "\n";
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
  for (const SectionDef& def : schema()) {
    const Section s(ctx, root, def);
    for (const KeyDef& k : def.keys) k.read(s, k.name, sc);
    if (def.check) def.check(s, sc);
  }
  sc.resolved_toml = resolved_scene(sc, overrides);
  return sc;
}

Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  if (const std::string why = unreadable_input(file, kMaxSceneBytes); !why.empty())
    throw SceneError(file.string(), 0, "", "", "cannot read scene file: " + why);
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
