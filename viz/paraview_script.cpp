#include "viz/paraview_script.hpp"

#include "viz/vtk_output.hpp"

namespace cohpack::viz {

std::string paraview_script(const std::string& run_name, const std::string& color_by,
                            double tube_radius, bool contacts) {
  std::string s = R"PY(# cohpack run "@RUN@": open its VTK series in ParaView.
#   paraview --script=open_in_paraview.py      (GUI)
#   pvpython open_in_paraview.py [shot.png]    (no GUI; optionally save a screenshot)
# Particles: Point Gaussian representation with the sphere shader, scaled by the point array
# 'radius' (spheres at true radius), coloured by '@COLOR@'. Force network: line cells between
# touching centres (contacts.pvd) drawn as tubes coloured by 'normal_force'.
import os
import sys

from paraview.simple import *

HERE = os.path.dirname(os.path.abspath(__file__))
COLOR_BY = '@COLOR@'
TUBE_RADIUS = @TUBE@  # [m]
SHOW_FORCE_NETWORK = @CONTACTS@
PARTICLE_OPACITY = 1.0  # lower it to see the force network inside the bed

view = GetActiveViewOrCreate('RenderView')
scene = GetAnimationScene()


def show_last_time_step(source):
    # Show the end of the run (the settled bed) rather than its first frame.
    scene.UpdateAnimationUsingDataTimeSteps()
    times = source.TimestepValues
    if times:
        scene.AnimationTime = times[-1] if hasattr(times, '__len__') else times


def label_bar(array, title, location):
    bar = GetScalarBar(GetColorTransferFunction(array), view)
    bar.Title = title
    bar.ComponentTitle = ''
    try:
        bar.WindowLocation = location  # ParaView >= 5.10 spelling
    except Exception:
        pass


particles = PVDReader(registrationName='particles',
                      FileName=os.path.join(HERE, 'particles.pvd'))
show_last_time_step(particles)
pd = Show(particles, view)
pd.SetRepresentationType('Point Gaussian')
pd.ShaderPreset = 'Sphere'
pd.ScaleByArray = 1
pd.SetScaleArray = ['POINTS', 'radius']
pd.UseScaleFunction = 0
pd.GaussianRadius = 1.0
pd.Opacity = PARTICLE_OPACITY
ColorBy(pd, ('POINTS', COLOR_BY))
GetColorTransferFunction(COLOR_BY).ApplyPreset('Viridis (matplotlib)', True)
pd.RescaleTransferFunctionToDataRange(False, True)
pd.SetScalarBarVisibility(view, True)
label_bar(COLOR_BY, '@COLOR_TITLE@', 'Upper Right Corner')

box_file = os.path.join(HERE, 'box.vtp')
if os.path.exists(box_file):
    box = XMLPolyDataReader(registrationName='box', FileName=[box_file])
    bd = Show(box, view)
    bd.SetRepresentationType('Outline')
    bd.ColorArrayName = ['POINTS', '']
    bd.AmbientColor = [0.2, 0.2, 0.2]
    bd.DiffuseColor = [0.2, 0.2, 0.2]

contacts_file = os.path.join(HERE, 'contacts.pvd')
if SHOW_FORCE_NETWORK and os.path.exists(contacts_file):
    contacts = PVDReader(registrationName='contacts', FileName=contacts_file)
    tubes = Tube(registrationName='force network', Input=contacts)
    tubes.Radius = TUBE_RADIUS
    tubes.NumberofSides = 8
    td = Show(tubes, view)
    ColorBy(td, ('CELLS', 'normal_force'))
    GetColorTransferFunction('normal_force').ApplyPreset('Inferno (matplotlib)', True)
    td.RescaleTransferFunctionToDataRange(False, True)
    td.SetScalarBarVisibility(view, True)
    label_bar('normal_force', 'normal_force [N]', 'Upper Left Corner')

view.CameraPosition = [1.0, -1.6, 0.9]
view.CameraFocalPoint = [0.0, 0.0, 0.0]
view.CameraViewUp = [0.0, 0.0, 1.0]
view.ResetCamera()
Render(view)

shots = [a for a in sys.argv[1:] if a.lower().endswith('.png')]
if shots:
    SaveScreenshot(shots[0], view, ImageResolution=[1600, 1200])
)PY";
  const auto replace = [&](const std::string& key, const std::string& value) {
    for (std::size_t p = s.find(key); p != std::string::npos; p = s.find(key, p + value.size()))
      s.replace(p, key.size(), value);
  };
  std::string safe_name;
  for (char c : run_name) safe_name += (c == '"' || c == '\n' || c == '\\') ? '_' : c;
  replace("@RUN@", safe_name);
  replace("@COLOR_TITLE@",
          color_by +
              (array_unit(color_by).empty() ? std::string() : " [" + array_unit(color_by) + "]"));
  replace("@COLOR@", color_by);
  replace("@TUBE@", format_double(tube_radius));
  replace("@CONTACTS@", contacts ? "True" : "False");
  return s;
}

}  // namespace cohpack::viz
