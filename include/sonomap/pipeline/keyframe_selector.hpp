#pragma once
// Which frames of a real-time run get segmented: one at least every N frames, or sooner when the
// sensor has moved or turned enough since the last keyframe.

#include <cstddef>
#include <optional>

#include "sonomap/core/transform.hpp"

namespace sonomap::pipeline {

struct KeyframePolicy {
  int interval_frames = 10;    ///< a keyframe at least every N frames; 0: pose rule only
  double translation_m = 0.3;  ///< or once the sensor moved this far; 0: off
  double rotation_deg = 20.0;  ///< or once it turned this much; 0: off
};

class KeyframeSelector {
 public:
  explicit KeyframeSelector(const KeyframePolicy& policy) : policy_(policy) {}

  /// True if a frame at pose T_W_S, `frames_since` frames after the last keyframe, is due. The
  /// first frame is always due. Does not change state: call accept() once the frame is taken
  /// (a due frame the segmentation worker cannot take yet stays due for the next frame).
  [[nodiscard]] bool due(const Transform& T_W_S) const;
  void accept(const Transform& T_W_S);
  /// Counts one more frame since the last keyframe.
  void advance() { ++frames_since_; }

 private:
  KeyframePolicy policy_;
  std::optional<Transform> last_T_W_S_;
  std::size_t frames_since_ = 0;
};

}  // namespace sonomap::pipeline
