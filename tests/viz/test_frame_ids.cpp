// Issue 23 item 6 in the frame reader: particle and contact ids are doubles in a .vtp (any
// array type may be given), so an id that no int64 holds (1e300, NaN) or a wall index out of
// 0..5 is an InputError naming the file, not an undefined conversion.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>

#include "helpers.hpp"
#include "sim/fileio.hpp"
#include "viz/viz.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
using Catch::Matchers::Contains;
using vizt::TempDir;

namespace {

// `name` of `data` replaced by a double array holding `values`.
void replace_with_doubles(vtkDataSetAttributes* data, const char* name,
                          const std::vector<double>& values) {
  vtkNew<vtkDoubleArray> a;
  a->SetName(name);
  for (double v : values) a->InsertNextValue(v);
  data->RemoveArray(name);
  data->AddArray(a);
}

}  // namespace

TEST_CASE("frame reader: ids beyond int64 and wall indices beyond 0..5 are refused by name",
          "[viz][robustness]") {
  const TempDir dir;
  const double R = 50e-6;
  const State s = vizt::lattice(2, 1, 1, R);
  const std::vector<int> coordination(s.size(), 1);
  const Box box{4 * R, 2 * R, 2 * R};
  const std::filesystem::path particles = dir / "particles_000000.vtp",
                              contacts = dir / "contacts_000000.vtp";
  ContactRecord c{};
  c.i = 1;
  c.j = 0;
  c.point = Vec3(2 * R, R, R);
  c.n = Vec3(1, 0, 0);
  c.d = 1e-7;
  const auto write_frame = [&](const std::vector<double>& ids, const std::vector<double>& id_j) {
    const vtkSmartPointer<vtkPolyData> p = viz::particles_polydata(s, coordination, 0.0, box);
    replace_with_doubles(p->GetPointData(), "id", ids);
    viz::write_vtp(p, particles);
    const vtkSmartPointer<vtkPolyData> q = viz::contacts_polydata(s, {c}, 0.0);
    replace_with_doubles(q->GetCellData(), "id_j", id_j);
    viz::write_vtp(q, contacts);
  };
  write_frame({1000, 1001}, {1000});
  CHECK(viz::read_frame(particles, 7870).contacts.size() == 1);
  for (const double bad : {1e300, std::nan(""), -1.0, 9223372036854775808.0}) {
    write_frame({1000, bad}, {1000});
    CHECK_THROWS_AS(viz::read_frame(particles, 7870), InputError);
    CHECK_THROWS_WITH(viz::read_frame(particles, 7870),
                      Contains(particles.string() + ": particle id = "));
  }
  for (const double bad : {-7.0, -1e300}) {
    write_frame({1000, 1001}, {bad});
    CHECK_THROWS_WITH(viz::read_frame(particles, 7870),
                      Contains(contacts.string() + ": a wall contact's id_j (-1 - wall index"));
  }
  write_frame({1000, 1001}, {1e300});
  CHECK_THROWS_WITH(viz::read_frame(particles, 7870),
                    Contains(contacts.string() + ": a contact's particle id = 1e+300"));
}
