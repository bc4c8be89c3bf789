#pragma once
// The ParaView script written beside a run's outputs (open_in_paraview.py).
#include <string>

namespace cohpack::viz {

// Text of open_in_paraview.py for `paraview --script=open_in_paraview.py` or
// `pvpython open_in_paraview.py [shot.png]`: particles.pvd as Point Gaussian spheres at true
// radius coloured by `color_by`, contacts.pvd (if written) as tubes coloured by
// net_normal_force, their radius growing with its magnitude from tube_radius / 10 to
// tube_radius [m] at the frame's largest; box.vtp as an outline; the last time step shown.
std::string paraview_script(const std::string& run_name, const std::string& color_by,
                            double tube_radius, bool contacts);

}  // namespace cohpack::viz
