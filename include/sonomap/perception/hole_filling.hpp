#pragma once
// Paper Sec. IV: empty pixels of a projected image are filled with the mean color of their valid
// neighbours before the CNN sees the image. Filled pixels stay marked (PixelState::kFilled) so no
// label is ever carried back to a point that does not exist.

#include <cstdint>

#include "sonomap/core/image.hpp"
#include "sonomap/perception/projection.hpp"

namespace sonomap::perception {

struct HoleFillOptions {
  /// Each pass fills the empty pixels that have a valid pixel in their 3x3 neighbourhood, so a
  /// hole is closed up to this distance (pixels, Chebyshev) from its rim; the rest stays empty.
  int max_radius_px = 8;
  /// A pixel is filled only if at least this many of its 8 neighbours are valid (1..8); higher
  /// values fill more conservatively (ragged image borders stay empty).
  int min_valid_neighbours = 1;
  /// Pixels still empty after the passes (large holes: glass, black surfaces, beyond range) get
  /// the color of a push-pull pyramid fill, so the network never sees black blocks. They are
  /// marked kFilled like the others: no label goes to a point from them.
  bool fill_remaining = true;
};

/// Fills empty pixels of `color` in place. `state` holds PixelState values; pixels marked
/// kProjected or kFilled are valid sources; each pass reads the state at its start, so the
/// result does not depend on the scan order. Returns the number of pixels filled.
int fillHoles(Image<Rgb8>& color, Image<std::uint8_t>& state, const HoleFillOptions& options = {});

/// Push-pull fill: every pixel still kEmpty gets the mean color of the valid pixels of the
/// finest pyramid level (2x2 averages) where its cell has any, and is marked kFilled. Returns the
/// number of pixels filled (0 if the image has no valid pixel).
int fillRemainingHoles(Image<Rgb8>& color, Image<std::uint8_t>& state);

/// Convenience overload for a projected image.
inline int fillHoles(ProjectedImage& image, const HoleFillOptions& options = {}) {
  return fillHoles(image.color, image.state, options);
}

}  // namespace sonomap::perception
