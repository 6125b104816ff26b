// ISO 3382-1 parameters from histograms of known closed form, and the impulse response's WAV.

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "sonomap/simulation/simulation.hpp"

namespace sonomap::simulation {
namespace {

/// An exponential decay of reverberation time t60_s from t0_s, every band the same.
EnergyHistogram exponentialDecay(double t60_s, double t0_s, double duration_s, double bin_s) {
  EnergyHistogram h;
  h.resize(static_cast<std::size_t>(std::llround(duration_s / bin_s)), bin_s);
  const double k = 6.0 * std::log(10.0) / t60_s;  // energy ~ exp(-k t)
  for (std::size_t i = 0; i < h.bins; ++i) {
    const double lo = static_cast<double>(i) * bin_s - t0_s, hi = lo + bin_s;
    if (hi <= 0) continue;
    // The exact integral over the bin: no discretization error in the expectations.
    const double e = (std::exp(-k * std::max(lo, 0.0)) - std::exp(-k * hi)) / k;
    for (int b = 0; b < kNumAnalysisBands; ++b) h.at(i, b) = e;
  }
  return h;
}

TEST(RoomParameters, ExponentialDecayGivesItsReverberationTimeAndClosedFormClarity) {
  const double t60 = 0.8, t0 = 0.01;
  const EnergyHistogram h = exponentialDecay(t60, t0, 4.0, 0.001);
  const BandParameters p = roomParameters(h, 2, t0);
  EXPECT_NEAR(p.edt_s, t60, 0.01 * t60);
  EXPECT_NEAR(p.t20_s, t60, 0.01 * t60);
  EXPECT_NEAR(p.t30_s, t60, 0.01 * t60);
  const double k = 6.0 * std::log(10.0) / t60;
  const double early50 = 1.0 - std::exp(-k * 0.05), early80 = 1.0 - std::exp(-k * 0.08);
  EXPECT_NEAR(p.c50_db, 10.0 * std::log10(early50 / (1.0 - early50)), 0.05);
  EXPECT_NEAR(p.c80_db, 10.0 * std::log10(early80 / (1.0 - early80)), 0.05);
  EXPECT_NEAR(p.d50, early50, 0.002);
  EXPECT_NEAR(p.ts_s, 1.0 / k, 0.002);  // centre time of exp(-k t)
}

TEST(RoomParameters, UndefinedWhenTheDecayRangeIsNotReached) {
  // 1 s of a 10 s reverberation: only 6 dB of decay.
  const EnergyHistogram h = exponentialDecay(10.0, 0.0, 1.0, 0.001);
  const BandParameters p = roomParameters(h, 0, 0.0);
  EXPECT_TRUE(std::isnan(p.t30_s));
  EXPECT_TRUE(std::isnan(p.t20_s));
}

TEST(ImpulseResponse, DirectSoundAtItsSampleAndTheWavRoundTrips) {
  SpecularPath direct;
  direct.distance_m = 3.43;
  direct.delay_s = 0.03;
  direct.energy.fill(1.0 / (4 * M_PI * direct.distance_m * direct.distance_m));
  EnergyHistogram late;
  late.resize(200, 0.001);
  for (std::size_t i = 40; i < 200; ++i)
    for (int b = 0; b < kNumAnalysisBands; ++b) late.at(i, b) = 1e-4 * std::exp(-0.02 * i);
  const auto ir = synthesizeImpulseResponse({direct}, late, {});
  ASSERT_EQ(ir.size(), 9600u);  // 0.2 s at 48 kHz
  std::size_t peak = 0;
  for (std::size_t i = 0; i < ir.size(); ++i)
    if (std::abs(ir[i]) > std::abs(ir[peak])) peak = i;
  EXPECT_EQ(peak, 1440u);  // 30 ms: the zero-phase band filters keep arrivals in place
  // Nothing 20 ms before the direct sound (the filters' symmetric skirts are shorter).
  double before = 0;
  for (std::size_t i = 0; i < 480; ++i) before += ir[i] * ir[i];
  EXPECT_LT(before, 1e-3 * ir[peak] * ir[peak]);

  const auto path = std::filesystem::temp_directory_path() / "sonomap_test_ir.wav";
  ASSERT_TRUE(writeWav(path, ir, 48000).ok());
  const auto back = readWav(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->second, 48000);
  EXPECT_EQ(back->first, ir);  // 32-bit float: exact
  std::filesystem::remove(path);
}

TEST(ImpulseResponse, UnreadableWavIsAnErrorNamingTheFile) {
  const auto path = std::filesystem::temp_directory_path() / "sonomap_test_bad.wav";
  { std::ofstream(path) << "RIFF not really"; }
  const auto back = readWav(path);
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.error().message.find(path.string()), std::string::npos);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace sonomap::simulation
