#pragma once
// Splitting a detected component into two stars (close pairs that the threshold merged).
//
// Three models are fitted to the component's centroid window (the window of the windowed
// centroid methods; saturated and non-finite pixels left out), all pixel-integrated
// Gaussians as in gaussian_fit.h:
//   single  b + F·E(x − c)                         (cx, cy, σ, F, b)          5 parameters
//   pair    b + F₁·E(x − c₁) + F₂·E(x − c₂)         (c₁, c₂, one σ, F₁, F₂, b) 8 parameters
//   streak  the streak model of streak_fit.h        (fit_streak, then F and b)  7 parameters
// The component is split into two stars when
//   (χ²_single − χ²_pair) / s ≥ split_sigma²,   s = max(1, χ²_pair / (N − 8)),
// i.e. the second star is as significant as a detection at split_sigma (for a PSF of known
// shape the χ² drop from adding it is the square of its matched-filter SNR; the default is
// the detection threshold k = 5), and the pair beats a streak by the BIC penalty of its one
// extra parameter, (χ²_streak − χ²_pair) / s ≥ ln N (a smeared star is not a pair). The
// threshold comes from the noise model, not from any data set.
// Noise: the component's background σ, plus the photon noise of the pair model, with the
// gain of CentroidOptions when given, otherwise with an effective gain estimated from the
// pair fit's residuals (a bright star's photon noise would otherwise read as structure).
// Both stars must fall on pixels of the component (not on a neighbouring star's wing),
// be at least min_separation apart, and the fainter must be at least 2·min_separation from
// any saturated pixel (the flat top of a saturated star, with its clipped noise, is not
// modelled; without this rule 1 of 100 simulated saturated stars was split).
//
// Cost: the fits run only for candidates, found by one pass over the component's pixels:
// components flagged blended by the detection, and components whose intensity-weighted
// second moments are elongated beyond screen_sigma times their noise (propagated from the
// background σ): z² = e₁²/var(e₁) + e₂²/var(e₂), e₁ = Mxx − Myy, e₂ = 2Mxy (χ² with 2 degrees
// of freedom for a round star, so ~exp(−screen_sigma²/2) of faint single stars are fitted),
// and whose ellipticity |λ₁ − λ₂| / (λ₁ + λ₂) is at least min_ellipticity (a pair d apart
// with flux fractions q, 1 − q and PSF σ has q(1−q)d² / (2σ² + q(1−q)d²): ≥ 0.27 for the
// pairs ≥ 3 px at ≤ 1:10 with σ = 1 px; bright round stars, saturated or not, are not
// fitted). The two-star fit starts from the single star plus one at its largest residual,
// and, when that fit fails the tests, from two equal stars on the moments' principal axis.
//
// Measured (blend_split_test.cc, σ = 1 px, 6 seeds each): pairs 2–8 px apart at 1:1 and 1:3
// and 3–8 px at 1:10 are resolved on every seed (2 px at 1:10: 4 of 6), brighter star within
// 0.03 px, fainter within 0.02 (1:1) / 0.08 (1:3) / 0.15 px (1:10) on average; no split on
// 350 single stars (faint, bright, saturated, streaked 6–12 px), nor on 175 of them fitted
// without the pre-test. On the peer's frames (bench_lost) it resolves the one merged pair
// bright enough (4 px apart, second star 5.2 σ) and adds no false point, at +1.5–2.3, +8.6–12.8
// and +3.5–5.6 ms CPU per frame (lost_0 static, lost_1 streaked, lost_2 static; 2.0–2.3 ms
// without; two runs, load 7–11 on 2 cores): the fits cost 0.1–0.3 ms per candidate, the
// streak comparison of an accepted pair ~3 ms.
// On the real night-sky frames (data/real) it splits 3 and 1 bright stars whose PSF is not
// a circular Gaussian into pairs 1.8–3.1 px apart (possibly real doubles, unverified), which
// moves their centroids. Hence off by default.
#include "startrail/extract/centroid.h"
#include "startrail/extract/detection.h"
#include "startrail/image/image.h"

namespace startrail {

struct BlendSplitOptions {
  bool enabled = false;          // split close pairs (extract_star_points; never in kStreak
                                 // mode); off by default: see the figures above
  double screen_sigma = 3.0;     // candidate pre-test: elongation significance (see above)
  double min_ellipticity = 0.1;  // candidate pre-test (see above)
  double split_sigma = 5.0;      // the second star's significance needed (see above)
  double min_separation = 1.5;   // pixels between the two fitted stars
  int min_pixels = 5;            // smaller components are never split
};

struct SplitStar {
  double x = 0, y = 0;  // pixels
  double flux = 0;      // fitted flux, ADU
  double sigma_xy = 0;  // 1-σ per axis from the fit's covariance, pixels
  double peak = 0;      // value of the pixel at (x, y) above the local background, ADU
};

struct BlendSplitResult {
  bool candidate = false;  // passed the pre-test; the fits ran
  bool split = false;      // two stars
  SplitStar stars[2];      // brighter first (when split)
  double chi2_single = 0;  // of the fitted models, in the final weights
  double chi2_pair = 0;
  double chi2_streak = 0;   // +inf when the streak fit failed
  double significance = 0;  // √((χ²_single − χ²_pair)/s), in σ (0 when not fitted)
  double separation = 0;    // pixels between the fitted pair
  double elongation_z = 0;  // the pre-test statistic z (see above)
};

// The pre-test's statistics (blended components pass regardless).
struct Elongation {
  double z = 0;            // significance of the moments' elongation (see above)
  double ellipticity = 0;  // |λ₁ − λ₂| / (λ₁ + λ₂) of the intensity-weighted moments
};
Elongation component_elongation(const Image& image, const Component& c);

// Decides one or two stars for a component. Never throws for a valid component.
BlendSplitResult split_blend(const Image& image, const Component& c, const CentroidOptions& co,
                             const BlendSplitOptions& o = {});

}  // namespace startrail
