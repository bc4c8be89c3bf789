#include "sim/checkpoint.hpp"

#include <array>
#include <cstring>
#include <fstream>
#include <iterator>
#include <type_traits>

#include "sim/fileio.hpp"
#include "sim/memory.hpp"

namespace cohpack {

namespace {

constexpr char kMagic[] = "COHPACK-CHECKPOINT\n";
constexpr std::size_t kMagicSize = sizeof kMagic - 1;
constexpr std::uint32_t kVersion = 2;  // 2: the run id after the kind
constexpr std::uint32_t kByteOrder = 0x01020304;

std::uint64_t fnv1a(const char* p, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t k = 0; k < n; ++k) {
    h ^= std::uint8_t(p[k]);
    h *= 1099511628211ull;
  }
  return h;
}

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    buf_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T, class A>
  void vec(const std::vector<T, A>& v) {
    pod(std::uint64_t(v.size()));
    if constexpr (std::is_same_v<T, Vec3>) {
      for (const Vec3& x : v) pod(std::array<double, 3>{x.x(), x.y(), x.z()});
    } else {
      static_assert(std::is_trivially_copyable_v<T>);
      buf_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    }
  }
  void str(const std::string& s) {
    pod(std::uint64_t(s.size()));
    buf_ += s;
  }
  std::string& buffer() { return buf_; }

 private:
  std::string buf_;
};

// Reads with bounds checks; any failure is a damaged file.
class Reader {
 public:
  Reader(const std::string& data, std::size_t end, std::string file)
      : data_(data), end_(end), file_(std::move(file)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(file_ + ": not a usable cohpack checkpoint: " + what);
  }
  template <class T>
  T pod() {
    T v;
    need(sizeof v, "a field");
    std::memcpy(&v, data_.data() + pos_, sizeof v);
    pos_ += sizeof v;
    return v;
  }
  template <class T, class Vector = std::vector<T>>
  Vector vec(const char* name) {
    const auto n = pod<std::uint64_t>();
    const std::size_t each = std::is_same_v<T, Vec3> ? 3 * sizeof(double) : sizeof(T);
    if (n > (end_ - pos_) / each) fail(std::string("array ") + name + " runs past the end");
    Vector v(n);
    if constexpr (std::is_same_v<T, Vec3>) {
      for (Vec3& x : v) {
        const auto a = pod<std::array<double, 3>>();
        x = Vec3(a[0], a[1], a[2]);
      }
    } else {
      std::memcpy(v.data(), data_.data() + pos_, n * sizeof(T));
      pos_ += n * sizeof(T);
    }
    return v;
  }
  std::string str(const char* name) {
    const auto n = pod<std::uint64_t>();
    if (n > end_ - pos_) fail(std::string(name) + " runs past the end");
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::size_t position() const { return pos_; }
  void skip(std::size_t n) { pos_ += n; }

 private:
  void need(std::size_t n, const char* what) const {
    if (n > end_ - pos_) fail(std::string("cut short reading ") + what);
  }
  const std::string& data_;
  std::size_t end_;
  std::size_t pos_ = 0;
  std::string file_;
};

void write_state(Writer& w, const State& s) {
  w.vec(s.id);
  w.vec(s.R);
  w.vec(s.m);
  w.vec(s.inv_m);
  w.vec(s.inv_I);
  w.vec(s.x);
  w.vec(s.v);
  w.vec(s.w);
  w.vec(s.f);
  w.vec(s.t);
}

State read_state(Reader& r) {
  State s;
  s.id = r.vec<std::int64_t>("id");
  s.R = r.vec<double>("R");
  s.m = r.vec<double>("m");
  s.inv_m = r.vec<double>("inv_m");
  s.inv_I = r.vec<double>("inv_I");
  s.x = r.vec<Vec3, Vec3Array>("x");
  s.v = r.vec<Vec3, Vec3Array>("v");
  s.w = r.vec<Vec3, Vec3Array>("w");
  s.f = r.vec<Vec3, Vec3Array>("f");
  s.t = r.vec<Vec3, Vec3Array>("t");
  return s;
}

// Sizes and indices that the solver relies on: a checksum-clean file from a buggy writer
// must not make it read out of bounds.
void validate(const Checkpoint& ck, const Reader& r) {
  const SystemSnapshot& s = ck.system;
  const std::size_t N = s.state.size();
  const State& st = s.state;
  for (std::size_t n : {st.id.size(), st.m.size(), st.inv_m.size(), st.inv_I.size(), st.x.size(),
                        st.v.size(), st.w.size(), st.f.size(), st.t.size(), s.x_at_build.size()})
    if (n != N) r.fail("particle arrays of different lengths");
  if (s.wall_xi.size() != 6 * N || s.wall_energy.size() != 6 * N)
    r.fail("wall history is not 6 entries per particle");
  if (s.list_start.size() != N + 1 || s.list_start.front() != 0 ||
      s.list_start.back() != s.list_j.size())
    r.fail("neighbour list offsets do not match its entries");
  if (s.list_history.size() != s.list_j.size())
    r.fail("contact history is not aligned with the neighbour list");
  for (std::size_t i = 0; i < N; ++i) {
    if (s.list_start[i] > s.list_start[i + 1]) r.fail("neighbour list offsets decrease");
    for (std::uint32_t k = s.list_start[i]; k < s.list_start[i + 1]; ++k)
      if (s.list_j[k] <= i || s.list_j[k] >= N) r.fail("a neighbour index is out of range");
  }
  if (s.steps < 0 || ck.threads < 1 || ck.loop.segments < 1)
    r.fail("negative step count or thread count");
  if (!(ck.box.lx > 0 && ck.box.ly > 0 && ck.box.lz > 0)) r.fail("box size not positive");
}

}  // namespace

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& ck) {
  Writer w;
  w.buffer().append(kMagic, kMagicSize);
  w.pod(kVersion);
  w.pod(kByteOrder);
  w.pod(std::uint8_t(ck.kind));
  w.str(ck.run_id);
  w.str(ck.resolved_toml);
  w.pod(std::array<double, 3>{ck.box.lx, ck.box.ly, ck.box.lz});
  w.pod(std::uint8_t(ck.inserted));
  w.pod(std::int32_t(ck.threads));
  const SystemSnapshot& s = ck.system;
  write_state(w, s.state);
  w.vec(s.list_start);
  w.vec(s.list_j);
  // The history as two arrays, spring then energy (the format before PairHistory).
  std::vector<Vec3> list_xi;
  std::vector<double> list_energy;
  for (const PairHistory& h : s.list_history) {
    list_xi.push_back(h.xi);
    list_energy.push_back(h.E_t);
  }
  w.vec(list_xi);
  w.vec(list_energy);
  w.vec(s.x_at_build);
  w.pod(s.list_builds);
  w.vec(s.wall_xi);
  w.vec(s.wall_energy);
  w.pod(s.E_diss);
  w.pod(s.W_coh);
  w.pod(s.steps);
  w.pod(s.touching);
  w.pod(s.max_overlap_ratio);
  const LoopState& l = ck.loop;
  w.vec(l.frame_times);
  w.pod(std::array<std::uint8_t, 3>{l.settle_armed, l.warned_contact_time, l.warned_skin});
  w.pod(l.steps_before);
  w.pod(l.wall_before);
  w.pod(std::int32_t(l.segments));
  const std::uint64_t sum = fnv1a(w.buffer().data(), w.buffer().size());
  w.pod(sum);
  write_file_atomic(file, w.buffer());
}

Checkpoint read_checkpoint(const std::filesystem::path& file) {
  require_data_file(file, "the checkpoint");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": no checkpoint to read (missing or unreadable)");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string name = file.string();
  if (data.size() < kMagicSize + 8 + 8 || data.compare(0, kMagicSize, kMagic) != 0)
    throw InputError(name + ": not a cohpack checkpoint (no COHPACK-CHECKPOINT header)");
  const std::size_t body = data.size() - sizeof(std::uint64_t);
  Reader r(data, data.size(), name);
  r.skip(kMagicSize);
  const auto version = r.pod<std::uint32_t>();
  if (version == 1)
    r.fail(
        "format version 1, written by an older cohpack (without a run id); this cohpack reads "
        "version " +
        std::to_string(kVersion) +
        ": resume it with the cohpack that wrote it, or start the run anew");
  if (version != kVersion)
    r.fail("format version " + std::to_string(version) + ", this cohpack reads version " +
           std::to_string(kVersion));
  if (r.pod<std::uint32_t>() != kByteOrder) r.fail("written on a machine of another byte order");
  std::uint64_t stored;
  std::memcpy(&stored, data.data() + body, sizeof stored);
  if (stored != fnv1a(data.data(), body))
    r.fail("checksum mismatch (the file is truncated or damaged)");

  Reader b(data, body, name);
  b.skip(r.position());
  Checkpoint ck;
  const auto kind = b.pod<std::uint8_t>();
  if (kind > std::uint8_t(CheckpointKind::Failed)) b.fail("unknown checkpoint kind");
  ck.kind = CheckpointKind(kind);
  ck.run_id = b.str("the run id");
  ck.resolved_toml = b.str("the scene");
  const auto box = b.pod<std::array<double, 3>>();
  ck.box = {box[0], box[1], box[2]};
  ck.inserted = b.pod<std::uint8_t>() != 0;
  ck.threads = b.pod<std::int32_t>();
  SystemSnapshot& s = ck.system;
  s.state = read_state(b);
  s.list_start = b.vec<std::uint32_t>("list_start");
  s.list_j = b.vec<std::uint32_t>("list_j");
  const std::vector<Vec3> list_xi = b.vec<Vec3>("list_xi");
  const std::vector<double> list_energy = b.vec<double>("list_energy");
  if (list_energy.size() != list_xi.size())
    b.fail("contact history is not aligned with the neighbour list");
  for (std::size_t k = 0; k < list_xi.size(); ++k)
    s.list_history.push_back({list_xi[k], list_energy[k]});
  s.x_at_build = b.vec<Vec3, Vec3Array>("x_at_build");
  s.list_builds = b.pod<std::int64_t>();
  s.wall_xi = b.vec<Vec3>("wall_xi");
  s.wall_energy = b.vec<double>("wall_energy");
  s.E_diss = b.pod<double>();
  s.W_coh = b.pod<double>();
  s.steps = b.pod<std::int64_t>();
  s.touching = b.pod<std::uint64_t>();
  s.max_overlap_ratio = b.pod<double>();
  LoopState& l = ck.loop;
  l.frame_times = b.vec<double>("frame_times");
  const auto flags = b.pod<std::array<std::uint8_t, 3>>();
  l.settle_armed = flags[0] != 0;
  l.warned_contact_time = flags[1] != 0;
  l.warned_skin = flags[2] != 0;
  l.steps_before = b.pod<std::int64_t>();
  l.wall_before = b.pod<double>();
  l.segments = b.pod<std::int32_t>();
  if (b.position() != body) b.fail("unexpected bytes after the last field");
  validate(ck, b);
  return ck;
}

}  // namespace cohpack
