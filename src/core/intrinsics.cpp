#include "sonomap/core/intrinsics.hpp"

#include <cmath>

namespace sonomap {

PinholeIntrinsics PinholeIntrinsics::scaled(int new_width_px, int new_height_px) const {
  const double sx = static_cast<double>(new_width_px) / width_px;
  const double sy = static_cast<double>(new_height_px) / height_px;
  PinholeIntrinsics out = *this;
  out.width_px = new_width_px;
  out.height_px = new_height_px;
  out.fx_px = fx_px * sx;
  out.fy_px = fy_px * sy;
  // Pixel centers are at integer coordinates, so the principal point scales about -0.5.
  out.cx_px = (cx_px + 0.5) * sx - 0.5;
  out.cy_px = (cy_px + 0.5) * sy - 0.5;
  return out;
}

Status PinholeIntrinsics::validate(const std::string& what) const {
  if (width_px <= 0 || height_px <= 0) {
    return makeError("{}: image size {}x{} is not positive", what, width_px, height_px);
  }
  const bool finite =
      std::isfinite(fx_px) && std::isfinite(fy_px) && std::isfinite(cx_px) && std::isfinite(cy_px);
  if (!finite || fx_px <= 0.0 || fy_px <= 0.0) {
    return makeError("{}: focal lengths must be finite and positive (fx={}, fy={}, cx={}, cy={})",
                     what, fx_px, fy_px, cx_px, cy_px);
  }
  return {};
}

}  // namespace sonomap
