#include "viz/paraview_script.hpp"
#include "sim/text.hpp"

#include "viz/vtk_output.hpp"

namespace cohpack::viz {

std::string paraview_script(const std::string& run_name, const std::string& color_by,
                            double tube_radius, bool contacts) {
  std::string s = R"PY(# cohpack run "@RUN@": open its VTK series in ParaView.
#   paraview --script=open_in_paraview.py                   (GUI)
#   pvpython open_in_paraview.py                            (a window; close it to end)
#   pvpython open_in_paraview.py --screenshot shot.png      (also: a bare shot.png argument, or
#                                                           env COHPACK_SCREENSHOT=shot.png)
#   xvfb-run -a pvpython open_in_paraview.py --screenshot shot.png   (no X server)
# Particles: Point Gaussian representation with the sphere shader, scaled by the point array
# 'radius' (spheres at true radius), coloured by '@COLOR@'. Force network: line cells between
# touching centres (contacts.pvd) drawn as tubes whose radius grows with |net_normal_force| (the
# load a contact carries: compression > 0, tension < 0), coloured by it: blue (tension) - grey
# (0) - red (compression), each side over its own range, when both signs occur; a log scale
# when the forces are all compressive and span over two decades.
# Every file is checked as it is loaded (ParaView's readers only print their errors): a frame
# listed in a .pvd that is missing or does not load, or a particle frame with no particles,
# stops the script with a message naming the file (pvpython: exit code 1).
import os
import sys
import xml.etree.ElementTree as ET

import paraview
from paraview import servermanager
from paraview.simple import *

HERE = os.path.dirname(os.path.abspath(__file__))
COLOR_BY = '@COLOR@'
TUBE_RADIUS_MIN = @TUBE_MIN@  # [m], a contact without load
TUBE_RADIUS_MAX = @TUBE_MAX@  # [m], the largest |net_normal_force| of the frame
SHOW_FORCE_NETWORK = @CONTACTS@
PARTICLE_OPACITY = 1.0  # lower it to see the force network inside the bed
SCREENSHOT_SIZE = [1600, 1200]  # [px]
IN_GUI = bool(getattr(paraview, 'fromGUI', False))


def fail(message):
    # pvpython: exit 1; the GUI: an error in the Python shell / Output Messages, script stopped.
    message = 'open_in_paraview.py: error: ' + message
    if IN_GUI:
        raise RuntimeError(message)
    sys.stderr.write(message + '\n')
    sys.stderr.flush()
    try:
        servermanager.Disconnect()  # sys.exit with a live render view crashes pvpython
    except Exception:
        pass
    sys.exit(1)


def screenshot_path():
    # pvpython only (the GUI ignores these): --screenshot FILE, a FILE.png, $COHPACK_SCREENSHOT.
    if IN_GUI:
        return None
    args = sys.argv[1:]
    for i, a in enumerate(args):
        if a == '--screenshot':
            if i + 1 == len(args):
                fail('--screenshot needs a file name')
            return os.path.abspath(args[i + 1])
        if a.startswith('--screenshot='):
            return os.path.abspath(a.split('=', 1)[1])
    for a in args:
        if a.lower().endswith('.png'):
            return os.path.abspath(a)
    env = os.environ.get('COHPACK_SCREENSHOT', '')
    return os.path.abspath(env) if env else None


# VTK's error messages (a reader that cannot parse a file prints one and returns no data).
vtk_errors = []
try:
    from paraview.vtk import vtkOutputWindow

    vtkOutputWindow.GetInstance().AddObserver('ErrorEvent',
                                              lambda obj, event: vtk_errors.append(event))
except Exception:  # an older ParaView: the array and point checks below still apply
    pass


def pvd_frames(pvd):
    # The (time, file) entries of a .pvd, each file checked to exist.
    try:
        root = ET.parse(pvd).getroot()
    except (OSError, ET.ParseError) as e:
        fail('cannot read %s: %s' % (pvd, e))
    frames = []
    for d in root.iter('DataSet'):
        frames.append((float(d.get('timestep', '0')),
                       os.path.join(os.path.dirname(pvd), d.get('file', ''))))
    if not frames:
        fail('%s lists no frames' % pvd)
    for _, f in frames:
        if not os.path.isfile(f):
            fail('%s lists %s, which does not exist' % (pvd, f))
    return frames


def time_steps(source):
    times = source.TimestepValues
    if times is None:
        return []
    return list(times) if hasattr(times, '__len__') else [times]


def has_array(source, association, array):
    # In a built-in session the reader's output itself (an empty frame has its arrays too);
    # with a remote server ParaView's data information (which lists no arrays for an empty one).
    try:
        data = source.GetClientSideObject().GetOutputDataObject(0)
    except Exception:
        data = None
    if data is not None:
        fields = data.GetPointData() if association == 'POINTS' else data.GetCellData()
        return fields.GetAbstractArray(array) is not None
    info = source.GetDataInformation()
    if info.GetNumberOfPoints() == 0 and info.GetNumberOfCells() == 0:
        return True
    return array in (source.PointData if association == 'POINTS' else source.CellData).keys()


def load_series(name, pvd, association, array, need_points):
    # A PVD series, each time step read once: fails when one does not load (a VTK error, or
    # its array is missing) or, with need_points, has no points.
    frames = pvd_frames(pvd)
    errors = len(vtk_errors)
    source = PVDReader(registrationName=name, FileName=pvd)  # reads the first frame's header
    for t in time_steps(source) or [None]:
        if t is None:  # a series without times: one data set
            f = frames[0][1]
            source.UpdatePipeline()
        else:
            f = min(frames, key=lambda e: abs(e[0] - t))[1]
            source.UpdatePipeline(t)
        if len(vtk_errors) > errors:
            fail('ParaView cannot read %s (see the messages above)' % f)
        if not has_array(source, association, array):
            fail('%s did not load: no %s array' % (f, array))
        if need_points and source.GetDataInformation().GetNumberOfPoints() == 0:
            fail('%s is empty: no particles' % f)
    return source


view = GetActiveViewOrCreate('RenderView')
scene = GetAnimationScene()
shot = screenshot_path()
if shot:
    view.ViewSize = SCREENSHOT_SIZE  # render at the screenshot's size: fonts as on screen


def show_last_time_step(source):
    # Show the end of the run (the settled bed) rather than its first frame.
    scene.UpdateAnimationUsingDataTimeSteps()
    times = time_steps(source)
    if times:
        scene.AnimationTime = times[-1]


def label_bar(array, title, location):
    # A vertical bar with its title horizontal above it (a rotated title beside the bar
    # overlaps the tick labels) and labels in one format.
    bar = GetScalarBar(GetColorTransferFunction(array), view)
    bar.Title = title
    bar.ComponentTitle = ''
    bar.HorizontalTitle = 1
    bar.TitleJustification = 'Left' if 'Left' in location else 'Right'
    bar.TitleFontSize = 18
    bar.LabelFontSize = 16
    bar.TitleBold = 1
    bar.AutomaticLabelFormat = 0
    bar.LabelFormat = '%-#.1e'
    bar.RangeLabelFormat = '%-#.1e'
    bar.ScalarBarLength = 0.4
    try:
        bar.WindowLocation = location  # ParaView >= 5.10 spelling
    except Exception:
        pass


particles = load_series('particles', os.path.join(HERE, 'particles.pvd'), 'POINTS', 'radius',
                        True)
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
    errors = len(vtk_errors)
    box.UpdatePipeline()
    if len(vtk_errors) > errors or box.GetDataInformation().GetNumberOfPoints() == 0:
        fail('%s did not load' % box_file)
    bd = Show(box, view)
    bd.SetRepresentationType('Outline')
    bd.ColorArrayName = ['POINTS', '']
    bd.AmbientColor = [0.2, 0.2, 0.2]
    bd.DiffuseColor = [0.2, 0.2, 0.2]

def color_force_network(source):
    # The colours of net_normal_force at the shown (last) time step.
    times = time_steps(source)
    if times:
        source.UpdatePipeline(times[-1])
    lo, hi = source.CellData['net_normal_force'].GetRange()
    lut = GetColorTransferFunction('net_normal_force')
    lut.AutomaticRescaleRangeMode = 'Never'
    if lo < 0 < hi:  # tension and compression: diverging, each side over its own range
        lut.ColorSpace = 'Diverging'
        lut.RGBPoints = [lo, 0.2298, 0.2987, 0.7537, 0.0, 0.8654, 0.8654, 0.8654,
                         hi, 0.7057, 0.0156, 0.1502]
    elif lo > 0 and hi > 100 * lo:  # compression over decades: a log scale
        lut.ApplyPreset('Inferno (matplotlib)', True)
        lut.RescaleTransferFunction(lo, hi)
        lut.MapControlPointsToLogSpace()
        lut.UseLogScale = 1
    else:
        lut.ApplyPreset('Inferno (matplotlib)', True)
        lut.RescaleTransferFunction(min(lo, hi), max(hi, lo + 1e-30))


contacts_file = os.path.join(HERE, 'contacts.pvd')
if SHOW_FORCE_NETWORK and os.path.exists(contacts_file):
    contacts = load_series('contacts', contacts_file, 'CELLS', 'net_normal_force', False)
    # The tube radius follows |net_normal_force| (a point array: the Tube filter reads points).
    load = Calculator(registrationName='load magnitude', Input=contacts)
    load.AttributeType = 'Cell Data'
    load.ResultArrayName = 'load_magnitude'
    load.Function = 'abs(net_normal_force)'
    ends = CellDatatoPointData(registrationName='load at the ends', Input=load)
    ends.PassCellData = 1
    tubes = Tube(registrationName='force network', Input=ends)
    tubes.Scalars = ['POINTS', 'load_magnitude']
    tubes.VaryRadius = 'By Scalar'  # Radius at the smallest |f|, Radius x RadiusFactor at the largest
    tubes.Radius = TUBE_RADIUS_MIN
    tubes.RadiusFactor = TUBE_RADIUS_MAX / TUBE_RADIUS_MIN
    tubes.NumberofSides = 10
    td = Show(tubes, view)
    ColorBy(td, ('CELLS', 'net_normal_force'))
    color_force_network(contacts)
    td.SetScalarBarVisibility(view, True)
    label_bar('net_normal_force', 'net_normal_force [N]', 'Upper Left Corner')
show_last_time_step(particles)

view.CameraPosition = [1.0, -1.6, 0.9]
view.CameraFocalPoint = [0.0, 0.0, 0.0]
view.CameraViewUp = [0.0, 0.0, 1.0]
view.ResetCamera()
Render(view)

if shot:
    SaveScreenshot(shot, view, ImageResolution=SCREENSHOT_SIZE)
    if not os.path.isfile(shot):
        fail('cannot save the screenshot %s' % shot)
    print('open_in_paraview.py: saved %s' % shot)
elif not IN_GUI:
    Interact(view)  # pvpython: keep the window open until it is closed
)PY";
  const auto replace = [&](const std::string& key, const std::string& value) {
    for (std::size_t p = s.find(key); p != std::string::npos; p = s.find(key, p + value.size()))
      s.replace(p, key.size(), value);
  };
  std::string safe_name;
  for (char c : run_name) safe_name += (c == '"' || c == '\n' || c == '\\') ? '_' : c;
  replace("@RUN@", safe_name);
  replace("@COLOR_TITLE@", color_by + (frame_array_unit(color_by).empty()
                                           ? std::string()
                                           : " [" + frame_array_unit(color_by) + "]"));
  replace("@COLOR@", color_by);
  replace("@TUBE_MIN@", shortest(0.1 * tube_radius));
  replace("@TUBE_MAX@", shortest(tube_radius));
  replace("@CONTACTS@", contacts ? "True" : "False");
  return s;
}

}  // namespace cohpack::viz
