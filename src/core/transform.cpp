#include "sonomap/core/transform.hpp"

#include <cmath>

#include <Eigen/SVD>

namespace sonomap {

Expected<Transform> rigidTransformFromMatrix(const Eigen::Matrix4d& matrix, const std::string& what,
                                             const RigidityTolerance& tolerance) {
  if (!matrix.allFinite()) {
    return makeError("{}: pose has non-finite entries", what);
  }
  const Eigen::RowVector4d bottom = matrix.row(3);
  if ((bottom - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tolerance.bottom_row) {
    return makeError("{}: pose is not a rigid transform (last row is [{} {} {} {}], not [0 0 0 1])",
                     what, bottom(0), bottom(1), bottom(2), bottom(3));
  }
  const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
  const double orthonormality_error =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormality_error > tolerance.orthonormality) {
    return makeError(
        "{}: pose is not a rigid transform (rotation is not orthonormal, |R^T R - I| = {:.3g})",
        what, orthonormality_error);
  }
  const double det = rotation.determinant();
  if (std::abs(det - 1.0) > tolerance.determinant) {
    return makeError("{}: pose is not a rigid transform (det R = {:.6g}, expected 1)", what, det);
  }
  // Files store ~7-digit rotations; snap to the nearest rotation so that composing many poses
  // does not accumulate scale.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Transform T = Transform::Identity();
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = matrix.topRightCorner<3, 1>();
  return T;
}

Expected<Transform> rigidTransformFromQuaternion(const Eigen::Vector3d& t,
                                                 const Eigen::Quaterniond& q,
                                                 const std::string& what) {
  if (!t.allFinite() || !q.coeffs().allFinite()) {
    return makeError("{}: pose has non-finite entries", what);
  }
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-2) {
    return makeError("{}: quaternion norm is {:.6g}, expected 1", what, norm);
  }
  Transform T = Transform::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

}  // namespace sonomap
