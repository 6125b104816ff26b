#pragma once
// Private helpers shared by the dataset readers: whole-file reads, numeric text matrices and
// images, each returning errors that name the file and, for text, the line; and the association
// of streams by time.

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/core/image_header.hpp"
#include "sonomap/core/intrinsics.hpp"
#include "sonomap/io/tum_rgbd.hpp"

namespace sonomap::io::detail {

/// The bytes of a file; an error names the file if it is missing or unreadable.
[[nodiscard]] Expected<std::vector<std::uint8_t>> readFileBytes(const std::filesystem::path& path);

/// `text` without a leading UTF-8 byte-order mark (editors on Windows write one; it is not data).
[[nodiscard]] inline std::string_view withoutBom(std::string_view text) {
  return text.substr(0, 3) == "\xEF\xBB\xBF" ? text.substr(3) : text;
}

/// Splits a line on blanks (spaces, tabs, CR).
[[nodiscard]] std::vector<std::string_view> splitBlanks(std::string_view line);

/// Parses a whole token as a finite double.
[[nodiscard]] bool parseDouble(std::string_view token, double& value);

/// Reads a `rows` x `cols` matrix written as `rows` lines of `cols` blank-separated numbers
/// (blank lines ignored). Errors name the file and the 1-based line.
[[nodiscard]] Expected<Eigen::MatrixXd> readMatrixText(const std::filesystem::path& path, int rows,
                                                       int cols);

/// The same on text already in memory; `source` names it in errors (also used by fuzzing).
[[nodiscard]] Expected<Eigen::MatrixXd> parseMatrixText(std::string_view text,
                                                        const std::string& source, int rows,
                                                        int cols);

/// Reads a 3x3 camera matrix K (fx 0 cx; 0 fy cy; 0 0 1) for images of the given size.
[[nodiscard]] Expected<PinholeIntrinsics> readIntrinsicsFile(const std::filesystem::path& path,
                                                             int width_px, int height_px);

/// The same on text already in memory; `source` names it in errors.
[[nodiscard]] Expected<PinholeIntrinsics> parseIntrinsicsText(std::string_view text,
                                                              const std::string& source,
                                                              int width_px, int height_px);

/// Reads a 3x3 camera matrix K without an image size: the result has width_px = height_px = 0
/// (not valid yet; readers set the size from the images with intrinsicsForImage()). Checks the
/// pinhole form, that fx, fy are finite, positive and in [1, 100000] px, and cx, cy finite.
[[nodiscard]] Expected<PinholeIntrinsics> readCameraMatrixFile(const std::filesystem::path& path);

/// The same on text already in memory; `source` names it in errors.
[[nodiscard]] Expected<PinholeIntrinsics> parseCameraMatrixText(std::string_view text,
                                                                const std::string& source);

/// `K` with the size of the image `image_path` (width_px x height_px), validated: validate(),
/// focal lengths in [1, 100000] px, the principal point inside [0, width) x [0, height) and within
/// a quarter of the size from the centre (|cx - w/2| <= w/4, |cy - h/2| <= h/4). A principal
/// point outside or far off means the K is for another image size; the error names
/// `intrinsics_source`, the K, the image size and the image file.
[[nodiscard]] Expected<PinholeIntrinsics> intrinsicsForImage(
    const PinholeIntrinsics& K, int width_px, int height_px, const std::string& intrinsics_source,
    const std::filesystem::path& image_path);

/// Width and height of a PNG file from its header (signature + IHDR), without decoding it.
struct PngSize {
  int width_px = 0;
  int height_px = 0;
};
[[nodiscard]] Expected<PngSize> readPngSize(const std::filesystem::path& path);

/// Largest image any reader decodes: 64 megapixels (a 20000x20000 PNG of 1 MB would otherwise
/// make the decoder allocate gigabytes before anything is checked).
inline constexpr std::int64_t kMaxImagePixels = 64'000'000;
/// Largest side of a depth or color frame (sensors are far below; 8192 is 8K video).
inline constexpr int kMaxFrameSidePx = 8192;

/// The header-size reader of core (image_header.hpp), in this namespace for the readers here.
using ::sonomap::imageSizeFromHeader;

/// Refuses, before decoding, an image whose header announces more than kMaxImagePixels, or a side
/// longer than `max_side_px` (0: no side limit): "<file>: image is WxH (N megapixels), above the
/// limit of 64 megapixels".
[[nodiscard]] Status checkImageHeaderSize(const std::vector<std::uint8_t>& bytes,
                                          const std::filesystem::path& path, int max_side_px);

/// Decodes an 8-bit color image (JPEG or PNG, gray or color) into RGB. A JPEG without its
/// end-of-image marker is reported as truncated (libjpeg would silently return grey rows). Images
/// above kMaxImagePixels or kMaxFrameSidePx on a side are refused before decoding.
[[nodiscard]] Expected<Image<Rgb8>> readColorImage(const std::filesystem::path& path);

/// Decodes a single-channel 16-bit PNG and converts it to metres: depth = raw * metres_per_unit;
/// raw 0 and the values in `invalid_raw` become 0 (invalid). Same size limits as readColorImage.
[[nodiscard]] Expected<Image<float>> readDepthImage(const std::filesystem::path& path,
                                                    double metres_per_unit,
                                                    const std::vector<std::uint16_t>& invalid_raw);

/// Decodes a single-channel 8-bit PNG of category ids (ground-truth labels). Only the format is
/// checked here (not a PNG, truncated/corrupt, 16-bit or color are errors naming the file); the
/// caller checks size and values. Images above kMaxImagePixels are refused before decoding.
[[nodiscard]] Expected<Image<std::uint8_t>> readLabelImage(const std::filesystem::path& path);

/// One line of a TUM rgb.txt / depth.txt list.
struct TumListEntry {
  double timestamp_s = 0.0;
  std::string file;
};

/// Parses a TUM rgb.txt or depth.txt ('timestamp filename' lines, '#' comments). Timestamps must
/// increase strictly. Errors name `source` and the line.
[[nodiscard]] Expected<std::vector<TumListEntry>> parseTumImageList(std::string_view text,
                                                                    const std::string& source);

/// Parses a TUM groundtruth.txt ('timestamp tx ty tz qx qy qz qw'); timestamps increase strictly.
[[nodiscard]] Expected<std::vector<TumPoseSample>> parseTumGroundTruth(std::string_view text,
                                                                       const std::string& source);

/// The entry of `sorted` (ascending by time) nearest in time to `t`, or nullptr if none is
/// within `max_dt_s`; of two equally near, the later one. `time_of(entry)` gives an entry's time
/// in the unit of `t` (integer nanoseconds or seconds), `seconds_per_unit` converts it.
template <typename Entry, typename Time, typename TimeOf>
const Entry* nearestWithin(const std::vector<Entry>& sorted, Time t, double max_dt_s,
                           double seconds_per_unit, TimeOf time_of) {
  const auto after = std::lower_bound(sorted.begin(), sorted.end(), t,
                                      [&](const Entry& e, Time v) { return time_of(e) < v; });
  const Entry* best = nullptr;
  if (after != sorted.end()) best = &*after;
  if (after != sorted.begin()) {
    const Entry* before = &*(after - 1);
    // Differences taken larger minus smaller: Time may be unsigned.
    if (best == nullptr || t - time_of(*before) < time_of(*best) - t) best = before;
  }
  if (best == nullptr) return nullptr;
  const Time bt = time_of(*best);
  const Time dt = bt > t ? bt - t : t - bt;
  if (static_cast<double>(dt) * seconds_per_unit > max_dt_s) return nullptr;
  return best;
}

}  // namespace sonomap::io::detail
