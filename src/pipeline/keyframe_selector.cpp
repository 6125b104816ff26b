#include "sonomap/pipeline/keyframe_selector.hpp"

#include <cmath>
#include <numbers>

namespace sonomap::pipeline {

bool KeyframeSelector::due(const Transform& T_W_S) const {
  if (!last_T_W_S_) return true;
  if (policy_.interval_frames > 0 &&
      frames_since_ >= static_cast<std::size_t>(policy_.interval_frames)) {
    return true;
  }
  const Transform delta = last_T_W_S_->inverse() * T_W_S;
  if (policy_.translation_m > 0.0 && delta.translation().norm() >= policy_.translation_m) {
    return true;
  }
  if (policy_.rotation_deg > 0.0) {
    const double angle_deg = Eigen::AngleAxisd(delta.rotation()).angle() * 180.0 / std::numbers::pi;
    if (angle_deg >= policy_.rotation_deg) return true;
  }
  return false;
}

void KeyframeSelector::accept(const Transform& T_W_S) {
  last_T_W_S_ = T_W_S;
  frames_since_ = 0;
}

}  // namespace sonomap::pipeline
