#pragma once
// Sound absorption by the atmosphere, ISO 9613-1:1993 (pure-tone attenuation coefficient,
// Eq. (3)-(5) and Annex B for the saturation vapour pressure).

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/core/error.hpp"

namespace sonomap::acoustics {

struct AtmosphereOptions {
  double temperature_c = 20.0;
  double relative_humidity_percent = 50.0;
  double pressure_kpa = 101.325;

  /// ISO 9613-1's range of validity, widened a little: -40..60 C, 0..100 %, 50..120 kPa.
  [[nodiscard]] Status validate() const;
};

/// ISO 9613-1 attenuation coefficient alpha at `frequency_hz`, in dB per metre of sound pressure
/// level.
[[nodiscard]] double airAttenuation_dB_per_m(double frequency_hz,
                                             const AtmosphereOptions& atmosphere);

/// The energy (intensity) attenuation coefficient m in 1/m, I(x) = I0 exp(-m x), as used in the
/// Sabine / Eyring air term 4 m V: m = alpha / (10 log10 e) = alpha / 4.343.
[[nodiscard]] double airEnergyAttenuation_per_m(double frequency_hz,
                                                const AtmosphereOptions& atmosphere);

/// airEnergyAttenuation_per_m at each analysis band (kAnalysisBands_hz).
[[nodiscard]] BandValues airEnergyAttenuationBands_per_m(const AtmosphereOptions& atmosphere);

/// Speed of sound in dry air, c = 331.3 sqrt(1 + T / 273.15) m/s (343.2 m/s at 20 C).
[[nodiscard]] double speedOfSound_m_s(double temperature_c);

}  // namespace sonomap::acoustics
