#include <gtest/gtest.h>

#include "sonomap/core/intrinsics.hpp"
#include "sonomap/core/transform.hpp"

namespace sonomap {
namespace {

TEST(Transform, AcceptsRigidMatrixAndSnapsRotation) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  m(0, 0) += 1e-5;  // a file's rounding
  m.topRightCorner<3, 1>() = Eigen::Vector3d(1, -2, 3);
  auto T = rigidTransformFromMatrix(m, "pose.txt");
  ASSERT_TRUE(T.ok());
  EXPECT_NEAR((T->linear().transpose() * T->linear() - Eigen::Matrix3d::Identity()).norm(), 0.0,
              1e-12);
  EXPECT_EQ(T->translation(), Eigen::Vector3d(1, -2, 3));
}

TEST(Transform, RejectsScaledReflectedAndNonFinite) {
  Eigen::Matrix4d scaled = Eigen::Matrix4d::Identity();
  scaled(0, 0) = 2.0;
  auto a = rigidTransformFromMatrix(scaled, "frame-000007.pose.txt");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().message.find("frame-000007.pose.txt"), std::string::npos);
  EXPECT_NE(a.error().message.find("orthonormal"), std::string::npos);

  Eigen::Matrix4d reflected = Eigen::Matrix4d::Identity();
  reflected(2, 2) = -1.0;
  auto b = rigidTransformFromMatrix(reflected, "p");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("det R"), std::string::npos);

  Eigen::Matrix4d nan = Eigen::Matrix4d::Identity();
  nan(1, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rigidTransformFromMatrix(nan, "p").ok());

  Eigen::Matrix4d bottom = Eigen::Matrix4d::Identity();
  bottom(3, 0) = 0.5;
  EXPECT_FALSE(rigidTransformFromMatrix(bottom, "p").ok());
}

TEST(Transform, QuaternionNormChecked) {
  EXPECT_TRUE(rigidTransformFromQuaternion({0, 0, 0}, Eigen::Quaterniond(1, 0, 0, 0), "gt").ok());
  EXPECT_FALSE(rigidTransformFromQuaternion({0, 0, 0}, Eigen::Quaterniond(2, 0, 0, 0), "gt").ok());
}

TEST(Intrinsics, ProjectBackProjectRoundTripAndScale) {
  PinholeIntrinsics K{640, 480, 585.0, 585.0, 320.0, 240.0};
  ASSERT_TRUE(K.validate("K").ok());
  const Eigen::Vector3f p = K.backProject(100.0f, 50.0f, 2.0f);
  const Eigen::Vector2d uv = K.project(p.cast<double>());
  EXPECT_NEAR(uv.x(), 100.0, 1e-4);
  EXPECT_NEAR(uv.y(), 50.0, 1e-4);
  const PinholeIntrinsics half = K.scaled(320, 240);
  EXPECT_DOUBLE_EQ(half.fx_px, 292.5);
  EXPECT_DOUBLE_EQ(half.cx_px, 159.75);
  PinholeIntrinsics bad = K;
  bad.fx_px = 0;
  EXPECT_FALSE(bad.validate("K").ok());
}

}  // namespace
}  // namespace sonomap
