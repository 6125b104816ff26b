#include "sonomap/acoustics/air_absorption.hpp"

#include <cmath>

namespace sonomap::acoustics {

Status AtmosphereOptions::validate() const {
  if (!std::isfinite(temperature_c) || temperature_c < -40.0 || temperature_c > 60.0) {
    return makeError("temperature {} C is outside -40..60 C", temperature_c);
  }
  if (!std::isfinite(relative_humidity_percent) || relative_humidity_percent < 0.0 ||
      relative_humidity_percent > 100.0) {
    return makeError("relative humidity {} % is outside 0..100 %", relative_humidity_percent);
  }
  if (!std::isfinite(pressure_kpa) || pressure_kpa < 50.0 || pressure_kpa > 120.0) {
    return makeError("pressure {} kPa is outside 50..120 kPa", pressure_kpa);
  }
  return {};
}

double airAttenuation_dB_per_m(double f, const AtmosphereOptions& atm) {
  constexpr double kReferencePressure_kpa = 101.325;
  constexpr double kReferenceTemperature_k = 293.15;  // T0
  constexpr double kTriplePoint_k = 273.16;           // T01
  const double T = atm.temperature_c + 273.15;
  const double pa_pr = atm.pressure_kpa / kReferencePressure_kpa;
  const double T_T0 = T / kReferenceTemperature_k;
  // Molar concentration of water vapour h in percent (ISO 9613-1 Annex B).
  const double C = -6.8346 * std::pow(kTriplePoint_k / T, 1.261) + 4.6151;
  const double psat_pr = std::pow(10.0, C);
  const double h = atm.relative_humidity_percent * psat_pr / pa_pr;
  // Relaxation frequencies of oxygen and nitrogen, Eq. (3) and (4).
  const double frO = pa_pr * (24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h));
  const double frN = pa_pr * std::pow(T_T0, -0.5) *
                     (9.0 + 280.0 * h * std::exp(-4.170 * (std::pow(T_T0, -1.0 / 3.0) - 1.0)));
  // Eq. (5).
  const double f2 = f * f;
  return 8.686 * f2 *
         (1.84e-11 / pa_pr * std::sqrt(T_T0) +
          std::pow(T_T0, -2.5) * (0.01275 * std::exp(-2239.1 / T) / (frO + f2 / frO) +
                                  0.1068 * std::exp(-3352.0 / T) / (frN + f2 / frN)));
}

double airEnergyAttenuation_per_m(double frequency_hz, const AtmosphereOptions& atmosphere) {
  // alpha is in dB of level per metre; intensity decays as 10^(-alpha x / 10) = exp(-m x).
  return airAttenuation_dB_per_m(frequency_hz, atmosphere) / (10.0 * std::log10(std::exp(1.0)));
}

BandValues airEnergyAttenuationBands_per_m(const AtmosphereOptions& atmosphere) {
  BandValues m{};
  for (int b = 0; b < kNumAnalysisBands; ++b) {
    m[b] = airEnergyAttenuation_per_m(kAnalysisBands_hz[b], atmosphere);
  }
  return m;
}

double speedOfSound_m_s(double temperature_c) {
  return 331.3 * std::sqrt(1.0 + temperature_c / 273.15);
}

}  // namespace sonomap::acoustics
