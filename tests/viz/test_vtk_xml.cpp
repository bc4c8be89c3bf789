// Every XML file a run writes (.vtp frames, box.vtp, .pvd series) is well-formed XML to a plain
// XML parser (libexpat, as ParaView's VTK uses it), not only to the VTK build that wrote it, and
// its arrays read back through VTK equal what the run wrote to final_state.csv.
#include <sys/wait.h>
#include <catch2/catch.hpp>

#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <expat.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>

#include "helpers.hpp"
#include "sim/state_io.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
namespace fs = std::filesystem;
using vizt::TempDir;

namespace {

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Parse `text` with expat, fed `chunk` bytes at a time (0: in one call, as a whole). Returns ""
// when well-formed, else expat's message with its line and column.
std::string expat_error(const std::string& text, std::size_t chunk) {
  XML_Parser p = XML_ParserCreate(nullptr);
  std::string error;
  const std::size_t step = chunk == 0 ? text.size() : chunk;
  std::size_t at = 0;
  do {
    const std::size_t n = std::min(step, text.size() - at);
    const bool last = at + n >= text.size();
    if (XML_Parse(p, text.data() + at, int(n), last ? 1 : 0) != XML_STATUS_OK) {
      error = std::string(XML_ErrorString(XML_GetErrorCode(p))) + " at line " +
              std::to_string(XML_GetCurrentLineNumber(p)) + ", column " +
              std::to_string(XML_GetCurrentColumnNumber(p));
      break;
    }
    at += n;
  } while (at < text.size());
  XML_ParserFree(p);
  return error;
}

int run(const std::string& args) {
  const std::string cmd = std::string(COHPACK_BINARY) + " run " + args + " > /dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// 200 spheres falling a short way: frames well over the 4 KB at which chunked parsing of a raw
// appended block fails in Debian 12's ParaView.
fs::path write_scene(const fs::path& dir, const std::string& encoding) {
  const fs::path f = dir / "scene.toml";
  std::ofstream(f) << R"([run]
name = "xml"
dt = 2e-7
t_end = 1e-3
seed = 5

[box]
lx = 1.5e-3
ly = 1.5e-3
initial_porosity = 0.8

[particles]
count = 200
distribution = "uniform"
radius = 75e-6
width = 20e-6

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
model = "hertz"
cohesion = "sjkr"
cohesion_energy_density = 0.28
van_der_waals = true
hamaker = 21.1e-20
rolling = "cdt"

[output]
every = 5e-4
snapshots = false
plots = false
)" + (encoding.empty() ? std::string() : "vtk_encoding = \"" + encoding + "\"\n");
  return f;
}

std::vector<fs::path> xml_files(const fs::path& out) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(out))
    if (e.path().extension() == ".vtp" || e.path().extension() == ".pvd") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The final particle frame's arrays equal final_state.csv (17 significant digits: exact).
void check_final_frame(const fs::path& out) {
  const State s = read_state_csv(out / "final_state.csv", 7870);
  fs::path last;
  for (const fs::path& f : xml_files(out))
    if (f.filename().string().rfind("particles_", 0) == 0) last = f;
  REQUIRE(!last.empty());
  const vtkSmartPointer<vtkPolyData> pd = viz::read_vtp(last);
  REQUIRE(pd->GetNumberOfPoints() == vtkIdType(s.size()));
  vtkPointData* p = pd->GetPointData();
  vtkDataArray *id = p->GetArray("id"), *R = p->GetArray("radius"), *v = p->GetArray("velocity"),
               *w = p->GetArray("angular_velocity"), *f = p->GetArray("force");
  REQUIRE((id && R && v && w && f));
  for (std::size_t i = 0; i < s.size(); ++i) {
    const vtkIdType k = vtkIdType(i);
    double x[3];
    pd->GetPoint(k, x);
    CHECK(id->GetTuple1(k) == double(s.id[i]));
    CHECK(R->GetTuple1(k) == s.R[i]);
    for (int c = 0; c < 3; ++c) {
      CHECK(x[c] == s.x[i][c]);
      CHECK(v->GetComponent(k, c) == s.v[i][c]);
      CHECK(w->GetComponent(k, c) == s.w[i][c]);
      CHECK(f->GetComponent(k, c) == s.f[i][c]);
    }
  }
}

}  // namespace

TEST_CASE("vtk xml: every file a run writes is well-formed XML to expat, whole and in chunks",
          "[vtk][xml]") {
  TempDir tmp;
  const fs::path out = tmp / "out";
  REQUIRE(run(write_scene(tmp.path(), "").string() + " --out " + out.string()) == 0);
  const std::vector<fs::path> files = xml_files(out);
  std::size_t frames = 0, large = 0;
  for (const fs::path& f : files) {
    INFO(f.string());
    const std::string text = slurp(f);
    CHECK(expat_error(text, 0) == "");
    CHECK(expat_error(text, 4096) == "");
    CHECK(expat_error(text, 1000) == "");
    if (f.extension() == ".vtp") {
      CHECK_NOTHROW(viz::read_vtp(f));
      ++frames;
      if (text.size() > 8192) ++large;
    }
  }
  // box.vtp and the frames at 0, 5e-4 and 1e-3 s (the final one) of particles and contacts; the
  // particle frames are over 8 KB.
  CHECK(frames == 1 + 2 * 3);
  CHECK(large >= 3);
  check_final_frame(out);
}

TEST_CASE("vtk xml: vtk_encoding = \"raw-appended\" writes the raw block VTK reads back",
          "[vtk][xml]") {
  TempDir tmp;
  const fs::path out = tmp / "raw";
  REQUIRE(run(write_scene(tmp.path(), "raw-appended").string() + " --out " + out.string()) == 0);
  std::size_t malformed = 0;
  for (const fs::path& f : xml_files(out)) {
    if (f.extension() != ".vtp") continue;
    INFO(f.string());
    const std::string text = slurp(f);
    CHECK(text.find("<AppendedData encoding=\"raw\">") != std::string::npos);
    CHECK_NOTHROW(viz::read_vtp(f));
    if (!expat_error(text, 4096).empty()) ++malformed;
  }
  // Why it is not the default: a plain XML parser rejects the raw particle frames.
  CHECK(malformed >= 3);
  check_final_frame(out);
  const std::string scene = slurp(out / "scene.toml");
  CHECK(scene.find("vtk_encoding = \"raw-appended\"") != std::string::npos);
}

TEST_CASE("vtk xml: a bad vtk_encoding is refused naming the key", "[vtk][xml]") {
  TempDir tmp;
  const fs::path scene = write_scene(tmp.path(), "base64");
  const std::string cmd = std::string(COHPACK_BINARY) + " check " + scene.string() + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  REQUIRE(pipe);
  std::string text;
  std::array<char, 512> buf;
  while (std::fgets(buf.data(), int(buf.size()), pipe)) text += buf.data();
  const int status = pclose(pipe);
  CHECK(WEXITSTATUS(status) == 2);
  CHECK_THAT(text, Catch::Matchers::Contains("output.vtk_encoding") &&
                       Catch::Matchers::Contains("base64") &&
                       Catch::Matchers::Contains("raw-appended"));
}
