#pragma once
// A geometric prior on the categories from the depth behind each pixel: ceilings and floors are
// horizontal (facing down and up), walls, windows and doors vertical. The network sees only
// color and confuses, e.g., the upper part of a wall with the ceiling; the surface normal says
// which is possible. Up is the camera's up (-y of the optical frame): the prior assumes a camera
// held roughly level (tilt below ~20 degrees), as on a robot or a hand-held Kinect.

#include <Eigen/Core>

#include "sonomap/core/image.hpp"
#include "sonomap/core/intrinsics.hpp"
#include "sonomap/perception/category_segmentation.hpp"

namespace sonomap::perception {

struct GeometricPriorOptions {
  /// |n . up| below this: a steep surface (more than 60 degrees from horizontal), which cannot be
  /// floor or ceiling. A level floor seen by a camera tilted by t has |n . up| = cos t, so this
  /// holds for tilts up to 60 degrees.
  float vertical_max_cos = 0.5f;
  /// |n . up| above this: a horizontal surface (within about 20 degrees), which cannot be a wall,
  /// window or door, nor ceiling when it faces up or floor when it faces down.
  float horizontal_min_cos = 0.94f;
  /// Factor on the probability of a category the surface cannot be (then renormalized): soft, so
  /// that a very confident network still wins over a noisy normal.
  float penalty = 0.02f;
  /// Normals from the points this many pixels left/right and above/below.
  int normal_step_px = 3;
  /// Neighbours farther apart in depth than this fraction of the depth lie across an edge: no
  /// normal there.
  float max_relative_depth_step = 0.08f;
};

/// Surface normals of an organized depth image (sensor frame, facing the camera); zero where
/// depth or a neighbour is missing or across a depth edge. `intrinsics` is scaled to the depth
/// image's size.
[[nodiscard]] Image<Eigen::Vector3f> depthNormals(const Image<float>& depth_m,
                                                  const PinholeIntrinsics& intrinsics,
                                                  const GeometricPriorOptions& options = {});

/// Applies the prior to `segmentation` (same size as `depth_m`): multiplies the probabilities of
/// impossible categories by options.penalty, renormalizes, recomputes labels. `up_S` is the
/// scene's up in the sensor frame (unit). Returns the number of pixels whose label changed.
int applyGeometricPrior(CategorySegmentation& segmentation, const Image<float>& depth_m,
                        const PinholeIntrinsics& intrinsics, const Eigen::Vector3f& up_S,
                        const GeometricPriorOptions& options = {});

}  // namespace sonomap::perception
