#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cohpack {
using Vec3 = Eigen::Vector3d;
}  // namespace cohpack
