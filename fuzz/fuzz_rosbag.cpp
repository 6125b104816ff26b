// libFuzzer target: the ROS bag reader (io/rosbag.hpp: the bag 2.0 container, bz2/lz4 chunks,
// the Image, CameraInfo and TFMessage decoders), through a file as `sonomap map x.bag` reads it.
// Every input either opens, with each frame read or refused, or is refused; every refusal names
// the file, and every frame read has a size, finite depth and a rigid pose.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "sonomap/io/rosbag.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("sonomap_fuzz_rosbag_" + std::to_string(::getpid()) + ".bag");
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  auto source = sonomap::io::BagSource::open(path);
  if (!source) {
    if (source.error().message.find(path.string()) == std::string::npos) __builtin_trap();
    return 0;
  }
  if ((*source)->size() == 0) __builtin_trap();
  for (std::size_t i = 0; i < (*source)->size() && i < 8; ++i) {
    auto frame = (*source)->read(i);
    if (!frame) {
      if (frame.error().message.find(path.string()) == std::string::npos) __builtin_trap();
      continue;
    }
    if (frame->depth_m.empty() || frame->color.width() != frame->depth_m.width()) __builtin_trap();
    for (std::size_t p = 0; p < frame->depth_m.size(); ++p) {
      if (!std::isfinite(frame->depth_m.data()[p]) || frame->depth_m.data()[p] < 0.0f) {
        __builtin_trap();
      }
    }
    const auto R = frame->T_W_S.linear();
    if (!frame->T_W_S.matrix().allFinite() || std::abs(R.determinant() - 1.0) > 1e-6) {
      __builtin_trap();
    }
  }
  return 0;
}
