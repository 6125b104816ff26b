// libFuzzer target: the ground-truth label image reader (8-bit single-channel PNG,
// io/file_reading.hpp readLabelImage), through a file as the readers use it. Every input either
// decodes to an image within the pixel budget or is refused with a message naming the file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "file_reading.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("sonomap_fuzz_label_" + std::to_string(::getpid()) + ".png");
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  auto image = sonomap::io::detail::readLabelImage(path);
  if (!image) {
    if (image.error().message.find(path.string()) == std::string::npos) __builtin_trap();
    return 0;
  }
  if (image->width() <= 0 || image->height() <= 0) __builtin_trap();
  if (static_cast<double>(image->width()) * image->height() > 64e6) __builtin_trap();
  return 0;
}
