#include "sonomap/simulation/impulse_response.hpp"

#include <sndfile.h>

#include <cmath>
#include <cstring>
#include <random>

#include "sonomap/core/atomic_file.hpp"

namespace sonomap::simulation {
namespace {

/// RBJ band-pass biquad (0 dB peak) of one octave around fc.
struct Biquad {
  double b0, b1, b2, a1, a2;
  static Biquad octave(double fc_hz, double fs_hz) {
    const double w0 = 2.0 * M_PI * fc_hz / fs_hz;
    const double alpha = std::sin(w0) * std::sinh(std::log(2.0) / 2.0 * 1.0 * w0 / std::sin(w0));
    const double a0 = 1.0 + alpha;
    return {alpha / a0, 0.0, -alpha / a0, -2.0 * std::cos(w0) / a0, (1.0 - alpha) / a0};
  }
  void run(std::vector<double>& x) const {
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (double& v : x) {
      const double y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = v;
      y2 = y1;
      y1 = y;
      v = y;
    }
  }
};

/// A growing in-memory file for libsndfile's virtual I/O.
struct MemoryFile {
  std::vector<char> bytes;
  sf_count_t position = 0;
};
sf_count_t memLength(void* user) {
  return static_cast<sf_count_t>(static_cast<MemoryFile*>(user)->bytes.size());
}
sf_count_t memSeek(sf_count_t offset, int whence, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  const sf_count_t base = whence == SEEK_SET   ? 0
                          : whence == SEEK_CUR ? f->position
                                               : static_cast<sf_count_t>(f->bytes.size());
  f->position = std::max<sf_count_t>(0, base + offset);
  return f->position;
}
sf_count_t memRead(void* ptr, sf_count_t count, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  const sf_count_t available = static_cast<sf_count_t>(f->bytes.size()) - f->position;
  const sf_count_t n = std::max<sf_count_t>(0, std::min(count, available));
  if (n > 0) std::memcpy(ptr, f->bytes.data() + f->position, static_cast<std::size_t>(n));
  f->position += n;
  return n;
}
sf_count_t memWrite(const void* ptr, sf_count_t count, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  const auto end = static_cast<std::size_t>(f->position + count);
  if (end > f->bytes.size()) f->bytes.resize(end);
  std::memcpy(f->bytes.data() + f->position, ptr, static_cast<std::size_t>(count));
  f->position += count;
  return count;
}
sf_count_t memTell(void* user) { return static_cast<MemoryFile*>(user)->position; }

}  // namespace

std::vector<float> synthesizeImpulseResponse(const std::vector<SpecularPath>& early,
                                             const EnergyHistogram& late,
                                             const ImpulseResponseOptions& options) {
  const double fs = options.sample_rate_hz;
  const auto n =
      static_cast<std::size_t>(std::ceil(static_cast<double>(late.bins) * late.bin_s * fs));
  std::vector<double> sum(n, 0.0), band(n);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (int b = 0; b < kNumAnalysisBands; ++b) {
    std::fill(band.begin(), band.end(), 0.0);
    // Energies are relative to 1 / (4 pi) (image_sources.hpp): times 4 pi, 1 / d^2 at 1 m.
    for (const SpecularPath& p : early) {
      const auto i = static_cast<std::size_t>(std::llround(p.delay_s * fs));
      if (i < n) band[i] += std::sqrt(4.0 * M_PI * p.energy[b]);
    }
    for (std::size_t j = 0; j < late.bins; ++j) {
      const double e = late.at(j, b);
      if (!(e > 0)) continue;
      const auto lo = static_cast<std::size_t>(static_cast<double>(j) * late.bin_s * fs);
      const auto hi =
          std::min(n, static_cast<std::size_t>(static_cast<double>(j + 1) * late.bin_s * fs));
      if (hi <= lo) continue;
      // White noise whose energy over the bin is 4 pi e; the band filter keeps its band's share,
      // as it does for the impulses (a flat-spectrum source).
      const double sigma = std::sqrt(4.0 * M_PI * e / static_cast<double>(hi - lo));
      for (std::size_t i = lo; i < hi; ++i) band[i] += sigma * gauss(rng);
    }
    const Biquad filter = Biquad::octave(acoustics::kAnalysisBands_hz[b], fs);
    filter.run(band);
    std::reverse(band.begin(), band.end());
    filter.run(band);
    std::reverse(band.begin(), band.end());
    for (std::size_t i = 0; i < n; ++i) sum[i] += band[i];
  }
  return {sum.begin(), sum.end()};
}

Status writeWav(const std::filesystem::path& path, const std::vector<float>& samples,
                int sample_rate_hz) {
  MemoryFile file;
  SF_VIRTUAL_IO io{memLength, memSeek, memRead, memWrite, memTell};
  SF_INFO info{};
  info.samplerate = sample_rate_hz;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
  SNDFILE* sf = sf_open_virtual(&io, SFM_WRITE, &info, &file);
  if (!sf) return makeError("{}: cannot encode WAV: {}", path.string(), sf_strerror(nullptr));
  const auto written = sf_write_float(sf, samples.data(), static_cast<sf_count_t>(samples.size()));
  sf_close(sf);
  if (written != static_cast<sf_count_t>(samples.size()))
    return makeError("{}: cannot encode WAV samples", path.string());
  return writeFileAtomically(path, [&](std::ostream& out) -> Status {
    out.write(file.bytes.data(), static_cast<std::streamsize>(file.bytes.size()));
    if (!out) return makeError("{}: write failed", path.string());
    return {};
  });
}

Expected<std::pair<std::vector<float>, int>> readWav(const std::filesystem::path& path) {
  if (Status s = checkRegularFileForReading(path); !s) return s.error();
  SF_INFO info{};
  SNDFILE* sf = sf_open(path.c_str(), SFM_READ, &info);
  if (!sf) return makeError("{}: {}", path.string(), sf_strerror(nullptr));
  if (info.channels != 1) {
    sf_close(sf);
    return makeError("{}: {} channels, expected mono", path.string(), info.channels);
  }
  std::vector<float> samples(static_cast<std::size_t>(info.frames));
  const sf_count_t got = sf_read_float(sf, samples.data(), info.frames);
  sf_close(sf);
  if (got != info.frames)
    return makeError("{}: truncated ({} of {} samples)", path.string(), got, info.frames);
  return std::make_pair(std::move(samples), info.samplerate);
}

}  // namespace sonomap::simulation
