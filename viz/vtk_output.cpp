#include "viz/vtk_output.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>
#include <system_error>

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCommand.h>
#include <vtkDoubleArray.h>
#include <vtkExecutive.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkTypeInt64Array.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include "sim/convert.hpp"
#include "sim/fileio.hpp"
#include "sim/memory.hpp"
#include "sim/text.hpp"

namespace cohpack::viz {

std::vector<int> size_classes(const std::vector<double>& radii) {
  std::vector<int> cls(radii.size(), 0);
  if (radii.empty()) return cls;
  const auto [lo_it, hi_it] = std::minmax_element(radii.begin(), radii.end());
  const double lo = *lo_it, hi = *hi_it;
  const double tol = 1e-9 * hi;
  std::vector<double> distinct(radii);
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end(),
                             [&](double a, double b) { return b - a <= tol; }),
                 distinct.end());
  if (distinct.size() <= 8) {
    for (std::size_t i = 0; i < radii.size(); ++i) {
      // The last distinct value not above R + tol.
      const auto it = std::upper_bound(distinct.begin(), distinct.end(), radii[i] + tol);
      cls[i] = int(it - distinct.begin()) - 1;
    }
    return cls;
  }
  constexpr int kBins = 5;
  for (std::size_t i = 0; i < radii.size(); ++i)
    cls[i] = clamp_index((radii[i] - lo) / (hi - lo) * kBins, kBins);
  return cls;
}

namespace {

vtkSmartPointer<vtkDoubleArray> double_array(const char* name, int components, vtkIdType n) {
  auto a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(name);
  a->SetNumberOfComponents(components);
  a->SetNumberOfTuples(n);
  return a;
}

vtkSmartPointer<vtkIntArray> int_array(const char* name, vtkIdType n) {
  auto a = vtkSmartPointer<vtkIntArray>::New();
  a->SetName(name);
  a->SetNumberOfTuples(n);
  return a;
}

void set_vec(vtkDoubleArray* a, vtkIdType i, const Vec3& v) {
  a->SetTypedComponent(i, 0, v.x());
  a->SetTypedComponent(i, 1, v.y());
  a->SetTypedComponent(i, 2, v.z());
}

void add_field(vtkPolyData* pd, const char* name, std::initializer_list<double> values) {
  vtkNew<vtkDoubleArray> a;
  a->SetName(name);
  for (double v : values) a->InsertNextValue(v);
  pd->GetFieldData()->AddArray(a);
}

// Cells of `count` consecutive entries each, connectivity 0, 1, 2, ...
vtkSmartPointer<vtkCellArray> simple_cells(vtkIdType cells, vtkIdType per_cell) {
  vtkNew<vtkIdTypeArray> offsets, conn;
  offsets->SetNumberOfValues(cells + 1);
  for (vtkIdType c = 0; c <= cells; ++c) offsets->SetValue(c, c * per_cell);
  conn->SetNumberOfValues(cells * per_cell);
  for (vtkIdType k = 0; k < cells * per_cell; ++k) conn->SetValue(k, k);
  auto ca = vtkSmartPointer<vtkCellArray>::New();
  ca->SetData(offsets, conn);
  return ca;
}

}  // namespace

vtkSmartPointer<vtkPolyData> particles_polydata(const State& s, std::span<const int> coordination,
                                                double time, const Box& box,
                                                const analysis::ParticleStress* stress,
                                                std::span<const double> local_solid_fraction,
                                                std::span<const std::uint8_t> rattler) {
  const vtkIdType n = vtkIdType(s.size());
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(n);
  auto id = vtkSmartPointer<vtkTypeInt64Array>::New();
  id->SetName("id");
  id->SetNumberOfTuples(n);
  auto radius = double_array("radius", 1, n), diameter = double_array("diameter", 1, n);
  auto velocity = double_array("velocity", 3, n), speed = double_array("speed", 1, n);
  auto omega = double_array("angular_velocity", 3, n);
  auto force = double_array("force", 3, n), fmag = double_array("force_magnitude", 1, n);
  auto coord = int_array("coordination", n), cls = int_array("size_class", n);
  auto sigma = double_array("stress", 9, n), pressure = double_array("pressure", 1, n);
  auto load = double_array("contact_force_sum", 1, n);
  auto phi = double_array("local_solid_fraction", 1, n);
  auto rattles = int_array("rattler", n);
  const bool has_stress = stress && stress->sigma.size() == s.size();
  const std::vector<int> classes = size_classes(s.R);
  for (vtkIdType i = 0; i < n; ++i) {
    const std::size_t k = std::size_t(i);
    points->SetPoint(i, s.x[k].x(), s.x[k].y(), s.x[k].z());
    id->SetValue(i, s.id[k]);
    radius->SetValue(i, s.R[k]);
    diameter->SetValue(i, 2 * s.R[k]);
    set_vec(velocity, i, s.v[k]);
    speed->SetValue(i, s.v[k].norm());
    set_vec(omega, i, s.w[k]);
    set_vec(force, i, s.f[k]);
    fmag->SetValue(i, s.f[k].norm());
    coord->SetValue(i, k < coordination.size() ? coordination[k] : 0);
    cls->SetValue(i, classes[k]);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        sigma->SetTypedComponent(i, 3 * a + b, has_stress ? stress->sigma[k](a, b) : 0.0);
    pressure->SetValue(i, has_stress ? stress->pressure[k] : 0.0);
    load->SetValue(i, has_stress ? stress->contact_force_sum[k] : 0.0);
    phi->SetValue(i, k < local_solid_fraction.size() ? local_solid_fraction[k]
                                                     : std::numeric_limits<double>::quiet_NaN());
    rattles->SetValue(i, k < rattler.size() ? rattler[k] : 0);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetVerts(simple_cells(n, 1));
  vtkPointData* p = pd->GetPointData();
  for (vtkAbstractArray* a : std::initializer_list<vtkAbstractArray*>{
           id, radius, diameter, velocity, speed, omega, force, fmag, coord, cls, sigma, pressure,
           load, phi, rattles})
    p->AddArray(a);
  p->SetActiveScalars("force_magnitude");
  add_field(pd, "TimeValue", {time});
  add_field(pd, "box", {box.lx, box.ly, box.lz});
  return pd;
}

vtkSmartPointer<vtkPolyData> contacts_polydata(const State& s,
                                               const std::vector<ContactRecord>& contacts,
                                               double time) {
  vtkIdType n = 0;
  for (const ContactRecord& c : contacts)
    if (c.d > 0) ++n;
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(2 * n);
  auto fn = double_array("normal_force", 1, n), ft = double_array("tangential_force", 3, n);
  auto fnet = double_array("net_normal_force", 1, n);
  auto overlap = double_array("overlap", 1, n), fcoh = double_array("cohesive_force", 1, n);
  auto wall = int_array("wall", n);
  auto id_i = vtkSmartPointer<vtkTypeInt64Array>::New(),
       id_j = vtkSmartPointer<vtkTypeInt64Array>::New();
  id_i->SetName("id_i");
  id_i->SetNumberOfTuples(n);
  id_j->SetName("id_j");
  id_j->SetNumberOfTuples(n);
  vtkIdType k = 0;
  for (const ContactRecord& c : contacts) {
    if (!(c.d > 0)) continue;
    const Vec3& a = s.x[c.i];
    const Vec3& b = c.j >= 0 ? s.x[std::size_t(c.j)] : c.point;
    points->SetPoint(2 * k, a.x(), a.y(), a.z());
    points->SetPoint(2 * k + 1, b.x(), b.y(), b.z());
    fn->SetValue(k, c.F_n);
    fnet->SetValue(k, c.F_n - c.F_coh);
    set_vec(ft, k, c.F_t);
    overlap->SetValue(k, c.d);
    fcoh->SetValue(k, c.F_coh);
    wall->SetValue(k, c.j < 0 ? 1 : 0);
    id_i->SetValue(k, s.id[c.i]);
    id_j->SetValue(k, c.j >= 0 ? s.id[std::size_t(c.j)] : std::int64_t(c.j));
    ++k;
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetLines(simple_cells(n, 2));
  vtkCellData* cd = pd->GetCellData();
  for (vtkAbstractArray* a :
       std::initializer_list<vtkAbstractArray*>{fn, fnet, ft, overlap, fcoh, wall, id_i, id_j})
    cd->AddArray(a);
  cd->SetActiveScalars("normal_force");
  add_field(pd, "TimeValue", {time});
  return pd;
}

vtkSmartPointer<vtkPolyData> box_polydata(const Box& box) {
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  for (int k = 0; k < 8; ++k)  // bit 0: x, bit 1: y, bit 2: z
    points->InsertNextPoint((k & 1) ? box.lx : 0.0, (k & 2) ? box.ly : 0.0, (k & 4) ? box.lz : 0.0);
  // Walls in the order of box_walls(): x low/high, y low/high, z low/high.
  const vtkIdType quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  vtkNew<vtkCellArray> polys;
  for (const auto& q : quads) polys->InsertNextCell(4, q);
  auto wall = int_array("wall", 6);
  for (int w = 0; w < 6; ++w) wall->SetValue(w, w);
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetPolys(polys);
  pd->GetCellData()->AddArray(wall);
  return pd;
}

void write_vtp(vtkPolyData* data, const std::filesystem::path& file, VtkEncoding encoding) {
  vtkNew<vtkXMLPolyDataWriter> w;
  w->SetInputData(data);
  if (encoding == VtkEncoding::Inline) {
    w->SetDataModeToBinary();
  } else {
    w->SetDataModeToAppended();
    w->EncodeAppendedDataOff();
  }
  w->SetCompressorTypeToZLib();
  w->SetHeaderTypeToUInt64();
  w->WriteToOutputStringOn();
  if (!w->Write()) throw OutputError("cannot encode the VTK frame " + file.string());
  write_file_atomic(file, w->GetOutputString());
}

vtkSmartPointer<vtkPolyData> read_vtp(const std::filesystem::path& file) {
  if (const std::string why = unreadable_data_file(file); !why.empty())
    throw InputError("cannot read " + file.string() + ": " + why);
  vtkNew<vtkXMLPolyDataReader> r;
  if (!r->CanReadFile(file.c_str()))
    throw InputError("cannot read " + file.string() + ": not a VTK XML PolyData (.vtp) file");
  // Collect VTK's error messages instead of letting them print to stderr.
  std::string errors;
  vtkNew<vtkCallbackCommand> on_error;
  on_error->SetClientData(&errors);
  on_error->SetCallback([](vtkObject*, unsigned long, void* client, void* call) {
    auto* text = static_cast<std::string*>(client);
    if (call && text->empty()) *text = static_cast<const char*>(call);
  });
  r->AddObserver(vtkCommand::ErrorEvent, on_error);
  r->SetReaderErrorObserver(on_error);  // the XML parser's and the data reader's errors
  r->SetParserErrorObserver(on_error);
  r->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, on_error);  // "returned failure"
  r->SetFileName(file.c_str());
  r->Update();
  if (!errors.empty() || r->GetErrorCode() != 0 || !r->GetOutput())
    throw InputError("cannot read " + file.string() + ": the .vtp file is damaged or truncated" +
                     (errors.empty() ? std::string() : " (" + errors + ")"));
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->ShallowCopy(r->GetOutput());
  return pd;
}

std::string PvdSeries::xml(const std::vector<std::pair<double, std::string>>& entries) {
  std::ostringstream s;
  s << "<?xml version=\"1.0\"?>\n"
       "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
       "  <Collection>\n";
  for (const auto& [t, f] : entries)
    s << "    <DataSet timestep=\"" << shortest(t) << "\" group=\"\" part=\"0\" file=\"" << f
      << "\"/>\n";
  s << "  </Collection>\n</VTKFile>\n";
  return s.str();
}

void PvdSeries::add(double time, const std::string& relative_file) {
  if (!entries_.empty() && entries_.back().second == relative_file)
    entries_.back().first = time;  // the same file rewritten (a final frame on a frame step)
  else
    entries_.emplace_back(time, relative_file);
  write_file_atomic(file_, xml(entries_));
}

void PvdSeries::reset(std::vector<std::pair<double, std::string>> entries) {
  entries_ = std::move(entries);
  write_file_atomic(file_, xml(entries_));
}

}  // namespace cohpack::viz
