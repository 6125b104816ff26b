#pragma once
// A broadband room impulse response from the simulation: the specular paths as impulses and the
// ray-traced energy as noise shaped bin by bin (the usual synthesis of hybrid simulators, e.g.
// Vorlaender 2008, sec. 11.4), each band filtered to its octave (2nd-order band-pass applied
// forward and backward, so arrivals keep their sample) and the bands summed.
//
// Scale: a flat-spectrum source whose direct sound at 1 m has amplitude 1 (in-band), so the
// samples are sound pressure relative to that; written as 32-bit float WAV, not normalized.

#include <cstdint>
#include <filesystem>
#include <vector>

#include "sonomap/simulation/image_sources.hpp"
#include "sonomap/simulation/ray_tracing.hpp"

namespace sonomap::simulation {

struct ImpulseResponseOptions {
  int sample_rate_hz = 48000;
  std::uint64_t seed = 1;
};

/// Samples for duration late.bins * late.bin_s. `late` is the ray-traced histogram (without the
/// specular paths it skipped); `early` the image-source paths.
[[nodiscard]] std::vector<float> synthesizeImpulseResponse(const std::vector<SpecularPath>& early,
                                                           const EnergyHistogram& late,
                                                           const ImpulseResponseOptions& options);

/// Writes mono 32-bit float WAV (libsndfile), atomically (temporary file, then rename).
[[nodiscard]] Status writeWav(const std::filesystem::path& path, const std::vector<float>& samples,
                              int sample_rate_hz);

/// Reads a mono WAV back (for tests and tools): samples and rate.
[[nodiscard]] Expected<std::pair<std::vector<float>, int>> readWav(
    const std::filesystem::path& path);

}  // namespace sonomap::simulation
