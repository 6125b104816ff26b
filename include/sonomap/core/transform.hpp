#pragma once
// Rigid transforms. Naming: T_A_B maps points from frame B into frame A (p_A = T_A_B * p_B);
// T_W_S is sensor -> world.

#include <Eigen/Geometry>

#include "sonomap/core/error.hpp"

namespace sonomap {

/// A rigid transform (rotation + translation), double precision.
using Transform = Eigen::Isometry3d;

/// Tolerances for accepting a 4x4 matrix read from a file as a rigid transform.
struct RigidityTolerance {
  double orthonormality = 1e-3;  ///< max |R^T R - I| entry
  double determinant = 1e-3;     ///< max |det R - 1|
  double bottom_row = 1e-9;      ///< max |[0 0 0 1] - last row| entry
};

/// Validates `matrix` as a rigid transform (finite, orthonormal rotation with det +1, bottom row
/// [0 0 0 1]) and re-orthonormalizes the rotation. `what` names the source in the error.
[[nodiscard]] Expected<Transform> rigidTransformFromMatrix(const Eigen::Matrix4d& matrix,
                                                           const std::string& what,
                                                           const RigidityTolerance& tolerance = {});

/// Builds a transform from a unit quaternion (qx qy qz qw, as in TUM files) and a translation;
/// rejects non-finite values and quaternions whose norm is far from 1.
[[nodiscard]] Expected<Transform> rigidTransformFromQuaternion(const Eigen::Vector3d& t,
                                                               const Eigen::Quaterniond& q,
                                                               const std::string& what);

}  // namespace sonomap
