#include "startrail/simulate/star_points.h"

#include <cmath>

#include "startrail/simulate/fast_random.h"

namespace startrail {

double CentroidSigma::rms() const { return std::sqrt(0.5 * (along * along + across * across)); }

CentroidSigma centroid_sigma_crb(double signal_e, double psf_sigma_px, double smear_px,
                                 double background_var_e2, bool photon_noise) {
  CentroidSigma s;
  if (!(signal_e > 0)) return s;
  const double base = psf_sigma_px * psf_sigma_px + 1.0 / 12.0;
  const double sa2 = base + smear_px * smear_px / 12.0, sb2 = base;
  const double sa = std::sqrt(sa2), sb = std::sqrt(sb2);
  const double n2 = signal_e * signal_e;
  const double bg_a = 8.0 * M_PI * sa2 * sa * sb * background_var_e2 / n2;
  const double bg_b = 8.0 * M_PI * sb2 * sb * sa * background_var_e2 / n2;
  const double ph_a = photon_noise ? sa2 / signal_e : 0.0;
  const double ph_b = photon_noise ? sb2 / signal_e : 0.0;
  s.along = std::sqrt(ph_a + bg_a);
  s.across = std::sqrt(ph_b + bg_b);
  return s;
}

FramePoints simulate_points(const FrameRenderer& renderer, const FrameTruth& frame,
                            const std::vector<StarTruth>& stars) {
  const ScenarioConfig& c = renderer.config();
  const SensorOptions& s = c.sensor;
  double bvar = 0;
  bool photon = false;
  switch (c.noise.mode) {
    case NoiseMode::kNone:
      break;
    case NoiseMode::kPhysical:
      bvar = renderer.background_e() + s.read_noise_e * s.read_noise_e;
      photon = true;
      break;
    case NoiseMode::kSnr:
      bvar = std::pow(frame.noise_sigma_adu * s.gain_e_per_adu, 2);
      break;
  }
  FramePoints out;
  // Stream 2^32 + frame: independent of the image noise of the same frame.
  FastRng rng(c.seed, (1ull << 32) + static_cast<std::uint64_t>(frame.frame));
  for (const StarTruth& st : stars) {
    StarPoint p;
    p.frame = st.frame;
    p.time_s = frame.time_s;
    p.x = st.x_mid;
    p.y = st.y_mid;
    p.flux = st.photons;
    p.peak = st.peak_e;
    p.hip = st.hip;
    if (st.peak_e + renderer.background_e() >= s.full_well_e) p.flags |= kFlagSaturated;
    out.truth.push_back(p);

    CentroidSigma sig;
    if (c.points.centroid_sigma_px > 0)
      sig.along = sig.across = c.points.centroid_sigma_px;
    else
      sig = centroid_sigma_crb(st.photons, c.imaging.psf_sigma_px, st.smear_px, bvar, photon);
    const double n_along = rng.normal(), n_across = rng.normal();
    if (bvar > 0 && st.peak_e / std::sqrt(bvar) < c.points.min_peak_snr) continue;
    const double ca = std::cos(st.smear_angle), sa = std::sin(st.smear_angle);
    StarPoint q = p;
    q.x = st.x_avg + sig.along * n_along * ca - sig.across * n_across * sa;
    q.y = st.y_avg + sig.along * n_along * sa + sig.across * n_across * ca;
    q.sigma_xy = sig.rms();
    out.noisy.push_back(q);
  }
  return out;
}

}  // namespace startrail
