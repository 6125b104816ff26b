#pragma once
// Room-acoustic parameters of ISO 3382-1:2009 from an energy-time histogram (energy per bin of
// the squared impulse response): Schroeder's backward-integrated decay curve, and from it EDT,
// T20, T30 (least-squares fits over 0..-10, -5..-25, -5..-35 dB); C50, C80, D50 and the centre
// time Ts, with time 0 at the direct sound.

#include <vector>

#include "sonomap/simulation/ray_tracing.hpp"

namespace sonomap::simulation {

/// Parameters of one band; NaN where undefined (a decay range the curve does not reach, no
/// energy).
struct BandParameters {
  double edt_s = 0.0, t20_s = 0.0, t30_s = 0.0;
  double c50_db = 0.0, c80_db = 0.0, d50 = 0.0, ts_s = 0.0;
};

/// Schroeder decay in dB (0 at t0_s) for one band, one value per bin from t0's bin on. The
/// energy past the histogram's end is added as the exponential continuation of its last quarter
/// (Lundeby's truncation compensation), so a decay ends where the response would, not at -inf.
[[nodiscard]] std::vector<double> schroederDecay_dB(const EnergyHistogram& h, int band,
                                                    double t0_s);

/// The parameters of one band; t0_s is the direct sound's arrival.
[[nodiscard]] BandParameters roomParameters(const EnergyHistogram& h, int band, double t0_s);

/// Reverberation time from a decay curve (dB per bin of width bin_s, 0 at index 0): -60 / slope
/// of the least-squares line through the points between top_db and bottom_db (e.g. -5, -35). NaN
/// if the curve does not fall below bottom_db.
[[nodiscard]] double decayTime_s(const std::vector<double>& decay_db, double bin_s, double top_db,
                                 double bottom_db);

}  // namespace sonomap::simulation
