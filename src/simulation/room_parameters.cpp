#include "sonomap/simulation/room_parameters.hpp"

#include <cmath>
#include <limits>

namespace sonomap::simulation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Energy of the band in [t0_s, t_s), bins split linearly at the ends.
double energyBetween(const EnergyHistogram& h, int band, double t0_s, double t_s) {
  double sum = 0.0;
  for (std::size_t i = 0; i < h.bins; ++i) {
    const double lo = static_cast<double>(i) * h.bin_s, hi = lo + h.bin_s;
    const double overlap = std::min(hi, t_s) - std::max(lo, t0_s);
    if (overlap > 0) sum += h.at(i, band) * overlap / h.bin_s;
  }
  return sum;
}

double truncatedTail(const EnergyHistogram& h, int band, std::size_t first) {
  // The exponential through the last quarter of the histogram (least squares in dB), integrated
  // from the end to infinity: the energy a finite simulation leaves out (Lundeby et al. 1995's
  // compensation), without which every decay would reach -35 dB at the end.
  const std::size_t begin = first + 3 * (h.bins - first) / 4;
  double st = 0, sd = 0, stt = 0, std_ = 0, n = 0;
  for (std::size_t i = begin; i < h.bins; ++i) {
    const double e = h.at(i, band);
    if (!(e > 0)) continue;
    const double t = (static_cast<double>(i) + 0.5) * h.bin_s, d = 10.0 * std::log10(e);
    st += t;
    sd += d;
    stt += t * t;
    std_ += t * d;
    n += 1;
  }
  if (n < 8) return 0.0;
  const double slope = (n * std_ - st * sd) / (n * stt - st * st);  // dB per second
  if (!(slope < 0)) return 0.0;
  const double end_s = static_cast<double>(h.bins) * h.bin_s;
  const double level_db = (sd - slope * st) / n + slope * (end_s - 0.5 * h.bin_s);
  const double rate = std::pow(10.0, level_db / 10.0) / h.bin_s;  // energy per second at the end
  const double k = -slope * std::log(10.0) / 10.0;                // energy ~ exp(-k t)
  return rate / k;
}

}  // namespace

std::vector<double> schroederDecay_dB(const EnergyHistogram& h, int band, double t0_s) {
  const auto first = static_cast<std::size_t>(std::max(0.0, t0_s / h.bin_s));
  std::vector<double> decay;
  if (first >= h.bins) return decay;
  decay.resize(h.bins - first);
  double tail = truncatedTail(h, band, first);
  for (std::size_t i = h.bins; i-- > first;) {
    tail += h.at(i, band);
    decay[i - first] = tail;
  }
  const double total = decay.front();
  for (double& d : decay) d = total > 0 && d > 0 ? 10.0 * std::log10(d / total) : -INFINITY;
  return decay;
}

double decayTime_s(const std::vector<double>& decay_db, double bin_s, double top_db,
                   double bottom_db) {
  // From the first point at or below top_db to the first point below bottom_db.
  std::size_t begin = decay_db.size(), end = decay_db.size();
  for (std::size_t i = 0; i < decay_db.size(); ++i) {
    if (begin == decay_db.size() && decay_db[i] <= top_db) begin = i;
    if (decay_db[i] < bottom_db) {
      end = i;
      break;
    }
  }
  if (end == decay_db.size() || begin >= end || end - begin < 2) return kNaN;
  double st = 0, sd = 0, stt = 0, std_ = 0;
  const auto n = static_cast<double>(end - begin);
  for (std::size_t i = begin; i < end; ++i) {
    const double t = (static_cast<double>(i) + 0.5) * bin_s;
    st += t;
    sd += decay_db[i];
    stt += t * t;
    std_ += t * decay_db[i];
  }
  const double slope = (n * std_ - st * sd) / (n * stt - st * st);
  return slope < 0 ? -60.0 / slope : kNaN;
}

BandParameters roomParameters(const EnergyHistogram& h, int band, double t0_s) {
  BandParameters p;
  const std::vector<double> decay = schroederDecay_dB(h, band, t0_s);
  p.edt_s = decayTime_s(decay, h.bin_s, 0.0, -10.0);
  p.t20_s = decayTime_s(decay, h.bin_s, -5.0, -25.0);
  p.t30_s = decayTime_s(decay, h.bin_s, -5.0, -35.0);
  const double end_s = static_cast<double>(h.bins) * h.bin_s;
  const double total = energyBetween(h, band, t0_s, end_s);
  if (!(total > 0)) {
    p.c50_db = p.c80_db = p.d50 = p.ts_s = kNaN;
    return p;
  }
  const double e50 = energyBetween(h, band, t0_s, t0_s + 0.050);
  const double e80 = energyBetween(h, band, t0_s, t0_s + 0.080);
  p.c50_db = 10.0 * std::log10(e50 / (total - e50));
  p.c80_db = 10.0 * std::log10(e80 / (total - e80));
  p.d50 = e50 / total;
  double moment = 0.0;
  for (std::size_t i = 0; i < h.bins; ++i) {
    const double t = (static_cast<double>(i) + 0.5) * h.bin_s;
    if (t >= t0_s) moment += (t - t0_s) * h.at(i, band);
  }
  p.ts_s = moment / total;
  return p;
}

}  // namespace sonomap::simulation
