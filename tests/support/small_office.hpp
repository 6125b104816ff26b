#pragma once
// The synthetic office along its robot path at 160x120 (a quarter of the sensor's size): the
// small, fast scene with ground truth that the pipeline tests map.

#include <cstddef>
#include <utility>

#include "sonomap/io/synthetic_scene.hpp"

namespace sonomap::test {

inline io::SyntheticSource smallOfficeSource(std::size_t frames) {
  io::SyntheticScene scene = io::makeOfficeScene();
  auto path = io::makeRobotPath(scene, frames);
  io::SyntheticSourceOptions options;
  options.width_px = 160;
  options.height_px = 120;
  options.fx_px = 131.25;
  options.fy_px = 131.25;
  return io::SyntheticSource(std::move(scene), std::move(path), options);
}

}  // namespace sonomap::test
