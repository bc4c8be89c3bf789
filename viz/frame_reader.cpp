// Reading a saved frame back into a State and its contact list, for `cohpack analyze FRAME.vtp`.
#include <limits>
#include <unordered_map>

#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkFieldData.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>

#include "sim/convert.hpp"
#include "sim/fileio.hpp"
#include "viz/viz.hpp"
#include "viz/vtk_output.hpp"

namespace cohpack::viz {

namespace {
vtkDataArray* require(vtkFieldData* data, const char* name, int components,
                      const std::filesystem::path& file) {
  vtkDataArray* a = data ? data->GetArray(name) : nullptr;
  if (!a || a->GetNumberOfComponents() != components)
    throw InputError(file.string() + ": no array '" + name + "' with " +
                     std::to_string(components) + " component(s): not a cohpack frame");
  return a;
}
}  // namespace

Frame read_frame(const std::filesystem::path& particles_vtp, double density) {
  Frame fr;
  const vtkSmartPointer<vtkPolyData> pd = read_vtp(particles_vtp);
  vtkPointData* p = pd->GetPointData();
  vtkDataArray* id = require(p, "id", 1, particles_vtp);
  vtkDataArray* R = require(p, "radius", 1, particles_vtp);
  vtkDataArray* v = require(p, "velocity", 3, particles_vtp);
  vtkDataArray* w = require(p, "angular_velocity", 3, particles_vtp);
  vtkDataArray* f = require(p, "force", 3, particles_vtp);
  vtkDataArray* box = require(pd->GetFieldData(), "box", 1, particles_vtp);
  if (box->GetNumberOfTuples() != 3)
    throw InputError(particles_vtp.string() + ": field 'box' must hold lx, ly, lz");
  fr.box = {box->GetTuple1(0), box->GetTuple1(1), box->GetTuple1(2)};
  if (vtkDataArray* t = pd->GetFieldData()->GetArray("TimeValue")) fr.time = t->GetTuple1(0);
  std::unordered_map<std::int64_t, std::uint32_t> index_of;
  const std::string id_what = particles_vtp.string() + ": particle id";
  for (vtkIdType k = 0; k < pd->GetNumberOfPoints(); ++k) {
    double x[3];
    pd->GetPoint(k, x);
    const std::int64_t pid =
        to_count(id->GetTuple1(k), std::numeric_limits<std::int64_t>::max(), id_what);
    index_of[pid] = std::uint32_t(k);
    fr.state.add(pid, Vec3(x[0], x[1], x[2]), R->GetTuple1(k), density);
    fr.state.v.back() = Vec3(v->GetTuple3(k));
    fr.state.w.back() = Vec3(w->GetTuple3(k));
    fr.state.f.back() = Vec3(f->GetTuple3(k));
  }

  // frames/particles_NNNNNN.vtp -> frames/contacts_NNNNNN.vtp, written with it.
  std::string name = particles_vtp.filename().string();
  if (name.rfind("particles_", 0) != 0) return fr;
  name.replace(0, 9, "contacts");
  const std::filesystem::path contacts_vtp = particles_vtp.parent_path() / name;
  if (!std::filesystem::exists(contacts_vtp)) return fr;
  const vtkSmartPointer<vtkPolyData> cd = read_vtp(contacts_vtp);
  vtkCellData* c = cd->GetCellData();
  vtkDataArray* fn = require(c, "normal_force", 1, contacts_vtp);
  vtkDataArray* ft = require(c, "tangential_force", 3, contacts_vtp);
  vtkDataArray* d = require(c, "overlap", 1, contacts_vtp);
  vtkDataArray* fc = require(c, "cohesive_force", 1, contacts_vtp);
  vtkDataArray* ii = require(c, "id_i", 1, contacts_vtp);
  vtkDataArray* jj = require(c, "id_j", 1, contacts_vtp);
  const std::string contact_id_what = contacts_vtp.string() + ": a contact's particle id";
  const std::string wall_what =
      contacts_vtp.string() + ": a wall contact's id_j (-1 - wall index 0..5)";
  const auto lookup = [&](double pid) {
    const std::int64_t id =
        to_count(pid, std::numeric_limits<std::int64_t>::max(), contact_id_what);
    const auto it = index_of.find(id);
    if (it == index_of.end())
      throw InputError(contacts_vtp.string() + ": a contact names particle id " +
                       std::to_string(id) + ", which is not in " + particles_vtp.string());
    return it->second;
  };
  for (vtkIdType k = 0; k < cd->GetNumberOfCells(); ++k) {
    ContactRecord r;
    r.i = lookup(ii->GetTuple1(k));
    const double j = jj->GetTuple1(k);  // < 0: -1 - wall index
    double b[3];
    cd->GetPoint(2 * k + 1, b);
    r.point = Vec3(b[0], b[1], b[2]);
    r.j = j < 0 ? -1 - to_count(-1 - j, 5, wall_what) : std::int32_t(lookup(j));
    const Vec3 from = j < 0 ? r.point : fr.state.x[std::size_t(r.j)];
    r.n = (fr.state.x[r.i] - from).normalized();
    r.F_n = fn->GetTuple1(k);
    r.F_t = Vec3(ft->GetTuple3(k));
    r.F_coh = fc->GetTuple1(k);
    r.d = d->GetTuple1(k);
    fr.contacts.push_back(r);
  }
  fr.has_contacts = true;
  return fr;
}

}  // namespace cohpack::viz
