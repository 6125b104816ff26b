// libFuzzer target: the 7-Scenes pose (4x4 text) and camera-intrinsics (3x3 text) parsers. The
// first byte picks the parser; the rest is the file's text.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "file_reading.hpp"  // src/io
#include "sonomap/core/transform.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  namespace detail = sonomap::io::detail;
  if (data[0] & 1) {
    auto K = detail::parseIntrinsicsText(text, "camera-intrinsics.txt", 640, 480);
    if (!K) {
      if (K.error().message.rfind("camera-intrinsics.txt: ", 0) != 0) __builtin_trap();
    }
    return 0;
  }
  auto matrix = detail::parseMatrixText(text, "frame-000000.pose.txt", 4, 4);
  if (!matrix) {
    if (matrix.error().message.rfind("frame-000000.pose.txt: ", 0) != 0) __builtin_trap();
    return 0;
  }
  auto T = sonomap::rigidTransformFromMatrix(Eigen::Matrix4d(*matrix), "frame-000000.pose.txt");
  if (T) {
    const Eigen::Matrix3d R = T->linear();
    if (!T->matrix().allFinite()) __builtin_trap();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6)
      __builtin_trap();
  }
  return 0;
}
