#pragma once
// Scene files: TOML parsed once into validated, typed structs (SI units throughout).
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sim/material.hpp"
#include "sim/types.hpp"

namespace cohpack {

enum class Distribution { Mono, Uniform, Gaussian };
enum class NormalModel { Hertz, Hooke };
enum class Cohesion { None, Sjkr };
enum class Rolling { None, Cdt };
// How VTK XML files store their arrays: Inline (base64 inside each DataArray element, zlib
// compressed: well-formed XML, read by every ParaView) or RawAppended (one raw binary block after
// the XML: smaller and faster, but not XML, so expat-based readers such as Debian 12's ParaView
// 5.11 reject it).
enum class VtkEncoding { Inline, RawAppended };
// A view of the run's snapshots: the cameras Iso (oblique, from +x -y +z), Front (along +y), Top
// (down -z); Cut adds renders/cut.png, the bed cut open at x = lx / 2 (viz/render.hpp).
enum class View { Iso, Front, Top, Cut };

// The scene-file spelling of each enumerator: the one list the loader, the resolved scene and
// to_string read.
template <class E>
struct EnumName {
  std::string_view name;
  E value;
};
inline constexpr std::array<EnumName<Distribution>, 3> kDistributionNames{
    {{"mono", Distribution::Mono},
     {"uniform", Distribution::Uniform},
     {"gaussian", Distribution::Gaussian}}};
inline constexpr std::array<EnumName<NormalModel>, 2> kNormalModelNames{
    {{"hertz", NormalModel::Hertz}, {"hooke", NormalModel::Hooke}}};
inline constexpr std::array<EnumName<Cohesion>, 2> kCohesionNames{
    {{"none", Cohesion::None}, {"sjkr", Cohesion::Sjkr}}};
inline constexpr std::array<EnumName<Rolling>, 2> kRollingNames{
    {{"none", Rolling::None}, {"cdt", Rolling::Cdt}}};
inline constexpr std::array<EnumName<VtkEncoding>, 2> kVtkEncodingNames{
    {{"inline", VtkEncoding::Inline}, {"raw-appended", VtkEncoding::RawAppended}}};
inline constexpr std::array<EnumName<View>, 4> kViewNames{
    {{"iso", View::Iso}, {"front", View::Front}, {"top", View::Top}, {"cut", View::Cut}}};

const char* to_string(Distribution d);
const char* to_string(NormalModel m);
const char* to_string(Cohesion c);
const char* to_string(Rolling r);
const char* to_string(VtkEncoding e);
const char* to_string(View v);
// The view of that name ("iso", "front", "top", "cut"), or nullopt.
std::optional<View> parse_view(std::string_view name);

// A user error in an input: which file (or "--set"), line (0 if unknown), key and value, and what
// was expected. Caught once in app/ and turned into a message and exit code 2.
class SceneError : public std::runtime_error {
 public:
  SceneError(std::string file, int line, std::string key, std::string value, std::string expected);
  const std::string file, key, value, expected;
  const int line;
};

struct RunConfig {
  std::string name;                        // run name; default output folder is out/<name>
  double dt = 0;                           // time step [s]
  double t_end = 0;                        // end time [s]
  double settle_speed = 0;                 // stop when mean |v| < this [m/s]; 0 disables
  std::int64_t settle_check_every = 1000;  // steps between settle tests
  std::uint64_t seed = 1;                  // insertion RNG seed
  int threads = 1;                         // OpenMP threads for the solver
  std::optional<double> skin;              // Verlet skin [m]; default: sim/system.hpp default_skin
  double max_overlap = 0.05;  // blow-up guard: stop when an overlap exceeds max_overlap x R
};

struct BoxConfig {
  double lx = 0, ly = 0;                   // [m]
  std::optional<double> lz;                // [m]; or derived from initial_porosity
  std::optional<double> initial_porosity;  // void fraction of the box at insertion
};

struct ParticlesConfig {
  int count = 0;
  Distribution distribution = Distribution::Mono;
  double radius = 0;    // mean radius [m]
  double width = 0;     // uniform: full range of the radius [m]
  double sigma = 0;     // gaussian: standard deviation of the radius [m]
  double truncate = 3;  // gaussian: redraw outside +- truncate sigma
  std::optional<std::filesystem::path> initial_state;  // absolute after loading
};

struct ContactConfig {
  NormalModel model = NormalModel::Hertz;
  double characteristic_velocity = 1.0;  // Hooke v_ch [m/s]
  Cohesion cohesion = Cohesion::None;
  double cohesion_energy_density = 0;  // SJKR k [J/m^3, as LIGGGHTS]
  bool van_der_waals = false;
  double hamaker = 0;        // H_a [J]
  double h_min = 1e-10;      // [m]
  double vdw_cutoff = 1e-6;  // surface gap beyond which vdW is cut [m]
  Rolling rolling = Rolling::None;
};

struct WallsConfig {
  bool cohesion = true;        // SJKR with the walls (when contact.cohesion = "sjkr")
  bool van_der_waals = false;  // sphere-plane vdW (when contact.van_der_waals = true)
};

struct OutputConfig {
  std::optional<std::string> dir;  // relative to the working directory; default out/<run.name>
  double every = 0;                // simulated seconds between frames; 0 = initial+final only
  bool frames = true;
  bool contacts = true;
  bool snapshots = true;
  bool plots = true;
  bool movie = true;  // renders/settling.ogv at the end (with frames and snapshots, >= 2 frames)
  bool ssao = true;   // ambient occlusion in the particle snapshots (not in the movie)
  std::string color_by = "pressure";      // a particle frame array (sim/frame_arrays.hpp)
  int render_every = 0;                   // render every k-th frame (0: initial and final only)
  std::vector<View> views = {View::Iso};  // one image per view, at least one
  int image_width = 1200, image_height = 900;
  double checkpoint_every = 600;  // wall-clock seconds between checkpoints; 0: only when stopped
  VtkEncoding vtk_encoding = VtkEncoding::Inline;
};

struct Scene {
  std::filesystem::path file;  // the scene file it was read from
  RunConfig run;
  BoxConfig box;
  ParticlesConfig particles;
  Material material;
  ContactConfig contact;
  WallsConfig walls;
  Vec3 gravity{0, 0, -9.81};
  OutputConfig output;
  std::string resolved_toml;  // the scene with every default filled in (written as OUT/scene.toml)
};

// Load and validate a scene file, applying --set overrides ("section.key=value", value in TOML).
// Throws SceneError naming file:line, key, value and expectation.
Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});
Scene parse_scene(const std::string& text, const std::filesystem::path& file,
                  const std::vector<std::string>& overrides = {});

// The scene files of a campaign's inputs: folders (every *.toml directly inside, sorted by name)
// and .toml files, in the order given. Throws InputError when an input is neither, a folder holds
// no scene, or nothing is given.
std::vector<std::filesystem::path> scene_files(const std::vector<std::filesystem::path>& inputs);

}  // namespace cohpack
