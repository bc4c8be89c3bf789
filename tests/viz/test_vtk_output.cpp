// VTK frames read back with vtkXMLPolyDataReader: every array with the right values; contacts,
// box, .pvd series; the file format (inline base64, zlib; or raw appended on request); read errors.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <sstream>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkFieldData.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>
#include <vtkXMLPolyDataReader.h>

#include "helpers.hpp"
#include "sim/fileio.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
using Catch::Matchers::Contains;
using vizt::TempDir;

namespace {

vtkSmartPointer<vtkPolyData> read_back(const std::filesystem::path& file) {
  vtkNew<vtkXMLPolyDataReader> r;
  r->SetFileName(file.c_str());
  r->Update();
  REQUIRE(r->GetErrorCode() == 0);
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->DeepCopy(r->GetOutput());
  return pd;
}

std::string slurp(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Three particles with distinct, known values.
State known_state() {
  State s;
  s.add(7, Vec3(1e-4, 2e-4, 3e-4), 5e-5, 7870);
  s.add(8, Vec3(2e-4, 2e-4, 3e-4), 6e-5, 7870);
  s.add(42, Vec3(4e-4, 1e-4, 6e-5), 6e-5, 7870);
  s.v = {Vec3(1, 2, 2), Vec3(0, -3, 4), Vec3(0, 0, 0)};
  s.w = {Vec3(10, 0, 0), Vec3(0, 20, 0), Vec3(0, 0, -30)};
  s.f = {Vec3(3e-6, 4e-6, 0), Vec3(0, 0, -1e-6), Vec3(1e-7, 2e-7, 2e-7)};
  return s;
}

}  // namespace

TEST_CASE("particle frame: every point array read back with its values", "[vtk]") {
  TempDir tmp;
  const State s = known_state();
  const Box box{6e-4, 5e-4, 7e-4};
  const std::vector<int> coord = {1, 1, 0};
  const auto file = tmp / "frames" / "particles_000003.vtp";
  std::filesystem::create_directories(file.parent_path());
  viz::write_vtp(viz::particles_polydata(s, coord, 1.25e-3, box), file);
  const auto pd = read_back(file);

  REQUIRE(pd->GetNumberOfPoints() == 3);
  REQUIRE(pd->GetNumberOfVerts() == 3);
  for (vtkIdType i = 0; i < 3; ++i) {
    double x[3];
    pd->GetPoint(i, x);
    CHECK(x[0] == s.x[i].x());
    CHECK(x[1] == s.x[i].y());
    CHECK(x[2] == s.x[i].z());
  }
  vtkPointData* p = pd->GetPointData();
  // Exactly the arrays the loader lets color_by name, in their order.
  REQUIRE(std::size_t(p->GetNumberOfArrays()) == particle_frame_arrays().size());
  for (std::size_t k = 0; k < particle_frame_arrays().size(); ++k) {
    const FrameArray& a = particle_frame_arrays()[k];
    const std::string name(a.name);
    INFO(name);
    CHECK(p->GetArrayName(int(k)) == name);
    REQUIRE(p->GetArray(name.c_str()) != nullptr);
    CHECK(p->GetArray(name.c_str())->GetNumberOfComponents() == a.components);
    CHECK(p->GetArray(name.c_str())->GetNumberOfTuples() == 3);
  }
  const auto val = [&](const char* name, vtkIdType i, int c = 0) {
    return p->GetArray(name)->GetComponent(i, c);
  };
  CHECK(val("id", 0) == 7);
  CHECK(val("id", 2) == 42);
  CHECK(val("radius", 1) == 6e-5);
  CHECK(val("diameter", 1) == 1.2e-4);
  CHECK(val("velocity", 1, 1) == -3);
  CHECK(val("speed", 0) == Approx(3.0));
  CHECK(val("speed", 1) == Approx(5.0));
  CHECK(val("angular_velocity", 2, 2) == -30);
  CHECK(val("force", 0, 1) == 4e-6);
  CHECK(val("force_magnitude", 0) == Approx(5e-6));
  CHECK(val("force_magnitude", 2) == Approx(3e-7));
  CHECK(val("coordination", 0) == 1);
  CHECK(val("coordination", 2) == 0);
  // Two distinct radii: size classes 0 (5e-5 m) and 1 (6e-5 m).
  CHECK(val("size_class", 0) == 0);
  CHECK(val("size_class", 1) == 1);
  CHECK(val("size_class", 2) == 1);
  CHECK(val("rattler", 1) == 0);  // no rattler flags given: none

  // The rattler flags as given (analysis::find_rattlers).
  const std::vector<std::uint8_t> rattler = {0, 1, 0};
  const auto flagged = tmp / "frames" / "particles_000004.vtp";
  viz::write_vtp(viz::particles_polydata(s, coord, 1.25e-3, box, nullptr, {}, rattler), flagged);
  const auto flagged_pd = read_back(flagged);
  vtkDataArray* r = flagged_pd->GetPointData()->GetArray("rattler");
  REQUIRE(r);
  CHECK(r->GetComponent(0, 0) == 0);
  CHECK(r->GetComponent(1, 0) == 1);
  CHECK(r->GetComponent(2, 0) == 0);
  std::filesystem::remove(flagged);

  vtkFieldData* fd = pd->GetFieldData();
  REQUIRE(fd->GetArray("TimeValue"));
  CHECK(fd->GetArray("TimeValue")->GetTuple1(0) == 1.25e-3);
  REQUIRE(fd->GetArray("box"));
  CHECK(fd->GetArray("box")->GetComponent(0, 0) == 6e-4);
  CHECK(fd->GetArray("box")->GetComponent(2, 0) == 7e-4);

  // Inline binary (base64 in each DataArray), zlib-compressed, no appended block; no temporary
  // file left beside it.
  const std::string text = slurp(file);
  CHECK_THAT(text, Contains("compressor=\"vtkZLibDataCompressor\""));
  CHECK_THAT(text, Contains("format=\"binary\""));
  CHECK(text.find("AppendedData") == std::string::npos);
  CHECK(text.find("format=\"appended\"") == std::string::npos);
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(file.parent_path()))
    ++files;
  CHECK(files == 1);
}

TEST_CASE("particle frame: stress and local solid fraction when given, else 0 and NaN", "[vtk]") {
  TempDir tmp;
  const State s = known_state();
  const Box box{6e-4, 5e-4, 7e-4};
  analysis::ParticleStress st;
  for (std::size_t i = 0; i < s.size(); ++i) {
    Eigen::Matrix3d m;
    m << 1, 2, 3, 4, 5, 6, 7, 8, 9;
    st.sigma.push_back(double(i + 1) * m);
    st.pressure.push_back(-5.0 * double(i + 1));
    st.contact_force_sum.push_back(1e-6 * double(i));
  }
  const std::vector<double> phi = {0.52, 0.61, std::nan("")};
  viz::write_vtp(viz::particles_polydata(s, {}, 0, box, &st, phi), tmp / "given.vtp");
  viz::write_vtp(viz::particles_polydata(s, {}, 0, box), tmp / "absent.vtp");
  const auto given = read_back(tmp / "given.vtp"), absent = read_back(tmp / "absent.vtp");
  const auto val = [](vtkPolyData* pd, const char* name, vtkIdType i, int c = 0) {
    return pd->GetPointData()->GetArray(name)->GetComponent(i, c);
  };
  CHECK(val(given, "stress", 1, 5) == 12);  // sigma_yz of particle 1: 2 x 6 (row-major)
  CHECK(val(given, "stress", 2, 6) == 21);  // sigma_zx of particle 2: 3 x 7
  CHECK(val(given, "pressure", 2) == -15);
  CHECK(val(given, "contact_force_sum", 1) == 1e-6);
  CHECK(val(given, "local_solid_fraction", 0) == 0.52);
  CHECK(val(given, "local_solid_fraction", 1) == 0.61);
  CHECK(std::isnan(val(given, "local_solid_fraction", 2)));  // a particle without a cell
  for (vtkIdType i = 0; i < 3; ++i) {
    CHECK(val(absent, "stress", i, 4) == 0);
    CHECK(val(absent, "pressure", i) == 0);
    CHECK(std::isnan(val(absent, "local_solid_fraction", i)));
  }
}

TEST_CASE("size classes: ranks of few distinct radii, else five radius bins", "[vtk]") {
  CHECK(viz::size_classes({1e-4, 1e-4, 1e-4}) == std::vector<int>{0, 0, 0});
  CHECK(viz::size_classes({2e-4, 1e-4, 2e-4, 3e-4}) == std::vector<int>{1, 0, 1, 2});
  std::vector<double> cont;
  for (int k = 0; k <= 100; ++k) cont.push_back(1e-4 + k * 1e-7);
  const std::vector<int> c = viz::size_classes(cont);
  CHECK(c.front() == 0);
  CHECK(c[50] == 2);
  CHECK(c.back() == 4);
  CHECK(viz::size_classes({}).empty());
}

TEST_CASE("contacts frame: lines between touching centres, walls to their point", "[vtk]") {
  TempDir tmp;
  const State s = known_state();
  std::vector<ContactRecord> contacts;
  // Pair 0-1, touching.
  contacts.push_back(
      {0, 1, Vec3(1.5e-4, 2e-4, 3e-4), Vec3(-1, 0, 0), 2e-6, Vec3(0, 1e-7, 0), 3e-7, 1e-6});
  // Pair 0-2 across a gap (vdW only): not a touching contact, left out.
  contacts.push_back({0, 2, Vec3(2e-4, 1e-4, 2e-4), Vec3(0, 0, 1), 0.0, Vec3::Zero(), 1e-8, -2e-7});
  // Particle 2 on the floor (wall 4: z low).
  contacts.push_back(
      {2, -5, Vec3(4e-4, 1e-4, 0), Vec3(0, 0, 1), 5e-6, Vec3(1e-8, 0, 0), 4e-7, 2e-7});
  const auto file = tmp / "contacts.vtp";
  viz::write_vtp(viz::contacts_polydata(s, contacts, 2e-3), file);
  const auto pd = read_back(file);
  REQUIRE(pd->GetNumberOfLines() == 2);
  vtkCellData* cd = pd->GetCellData();
  for (const char* name : {"normal_force", "net_normal_force", "tangential_force", "overlap",
                           "cohesive_force", "wall", "id_i", "id_j"}) {
    INFO(name);
    REQUIRE(cd->GetArray(name));
    CHECK(cd->GetArray(name)->GetNumberOfTuples() == 2);
  }
  CHECK(cd->GetArray("tangential_force")->GetNumberOfComponents() == 3);
  CHECK(cd->GetArray("normal_force")->GetTuple1(0) == 2e-6);
  CHECK(cd->GetArray("tangential_force")->GetComponent(0, 1) == 1e-7);
  CHECK(cd->GetArray("overlap")->GetTuple1(0) == 1e-6);
  CHECK(cd->GetArray("cohesive_force")->GetTuple1(0) == 3e-7);
  CHECK(cd->GetArray("wall")->GetTuple1(0) == 0);
  CHECK(cd->GetArray("id_i")->GetTuple1(0) == 7);
  CHECK(cd->GetArray("id_j")->GetTuple1(0) == 8);
  // The load: the normal law minus the attraction.
  CHECK(cd->GetArray("net_normal_force")->GetTuple1(0) == 2e-6 - 3e-7);
  CHECK(cd->GetArray("net_normal_force")->GetTuple1(1) == 5e-6 - 4e-7);
  CHECK(cd->GetArray("normal_force")->GetTuple1(1) == 5e-6);
  CHECK(cd->GetArray("wall")->GetTuple1(1) == 1);
  CHECK(cd->GetArray("id_j")->GetTuple1(1) == -5);

  // Line endpoints: centres of 0 and 1; centre of 2 and its point on the floor.
  vtkNew<vtkIdList> ids;
  pd->GetCellPoints(0, ids);
  double a[3], b[3];
  pd->GetPoint(ids->GetId(0), a);
  pd->GetPoint(ids->GetId(1), b);
  CHECK(a[0] == s.x[0].x());
  CHECK(b[0] == s.x[1].x());
  pd->GetCellPoints(1, ids);
  pd->GetPoint(ids->GetId(0), a);
  pd->GetPoint(ids->GetId(1), b);
  CHECK(a[2] == s.x[2].z());
  CHECK(b[2] == 0.0);
  CHECK(b[0] == 4e-4);

  // No contacts at all: a valid, empty frame.
  viz::write_vtp(viz::contacts_polydata(s, {}, 0.0), tmp / "empty.vtp");
  CHECK(read_back(tmp / "empty.vtp")->GetNumberOfLines() == 0);
}

TEST_CASE("box: the six walls as quads", "[vtk]") {
  TempDir tmp;
  viz::write_vtp(viz::box_polydata(Box{1e-3, 2e-3, 3e-3}), tmp / "box.vtp");
  const auto pd = read_back(tmp / "box.vtp");
  CHECK(pd->GetNumberOfPolys() == 6);
  double b[6];
  pd->GetBounds(b);
  CHECK(b[0] == 0);
  CHECK(b[1] == 1e-3);
  CHECK(b[3] == 2e-3);
  CHECK(b[5] == 3e-3);
  // Each quad lies in one wall plane.
  for (vtkIdType c = 0; c < 6; ++c) {
    double cb[6];
    pd->GetCell(c)->GetBounds(cb);
    const bool flat = cb[0] == cb[1] || cb[2] == cb[3] || cb[4] == cb[5];
    CHECK(flat);
  }
}

TEST_CASE(".pvd series: parses and lists every frame with its time", "[vtk]") {
  TempDir tmp;
  viz::PvdSeries pvd(tmp / "particles.pvd");
  const std::vector<double> times = {0.0, 1e-3, 2.0000000000000004e-3, 0.0125};
  for (std::size_t k = 0; k < times.size(); ++k)
    pvd.add(times[k], "frames/particles_00000" + std::to_string(k) + ".vtp");

  vtkNew<vtkXMLDataParser> parser;
  const std::string path = (tmp / "particles.pvd").string();
  parser->SetFileName(path.c_str());
  REQUIRE(parser->Parse() == 1);
  vtkXMLDataElement* root = parser->GetRootElement();
  REQUIRE(root);
  CHECK(std::string(root->GetName()) == "VTKFile");
  CHECK(std::string(root->GetAttribute("type")) == "Collection");
  vtkXMLDataElement* coll = root->FindNestedElementWithName("Collection");
  REQUIRE(coll);
  REQUIRE(coll->GetNumberOfNestedElements() == int(times.size()));
  for (int k = 0; k < coll->GetNumberOfNestedElements(); ++k) {
    vtkXMLDataElement* ds = coll->GetNestedElement(k);
    CHECK(std::string(ds->GetName()) == "DataSet");
    CHECK(std::stod(ds->GetAttribute("timestep")) == times[std::size_t(k)]);
    CHECK(std::string(ds->GetAttribute("file")) ==
          "frames/particles_00000" + std::to_string(k) + ".vtp");
  }
  // Times in their shortest round-trip form, not 0.0010000000000000000208.
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text.find("timestep=\"0.001\"") != std::string::npos);
  CHECK(text.find("timestep=\"0.0020000000000000005\"") != std::string::npos);
}

TEST_CASE("read_vtp: missing or damaged files are input errors naming the file", "[vtk]") {
  TempDir tmp;
  const auto missing = tmp / "nope.vtp";
  CHECK_THROWS_MATCHES(
      viz::read_vtp(missing), InputError,
      Catch::Matchers::Message("cannot read " + missing.string() + ": no such file"));
  const auto junk = tmp / "junk.vtp";
  std::ofstream(junk) << "this is not VTK\n";
  CHECK_THROWS_WITH(viz::read_vtp(junk), Contains(junk.string()));

  // A frame cut short (a crash while copying it, say).
  const State s = known_state();
  viz::write_vtp(viz::particles_polydata(s, {}, 0, Box{1e-3, 1e-3, 1e-3}), tmp / "full.vtp");
  const std::string text = slurp(tmp / "full.vtp");
  std::ofstream(tmp / "cut.vtp", std::ios::binary) << text.substr(0, text.size() / 2);
  CHECK_THROWS_AS(viz::read_vtp(tmp / "cut.vtp"), InputError);

  // Unwritable output: its folder is a regular file.
  std::ofstream(tmp / "afile") << "x";
  CHECK_THROWS_AS(viz::write_vtp(viz::box_polydata(Box{1, 1, 1}), tmp / "afile" / "box.vtp"),
                  OutputError);
}
