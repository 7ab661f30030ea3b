#pragma once
// Streaked frames: one star point per smeared star, at the streak's centre.
//
// Why: in a slew every star of a frame is smeared into a streak of nearly one length and
// direction (locally; a roll about the boresight turns the direction across the field). A
// faint streak's pixels sit near the detection threshold, so it is detected as one or more
// pieces ("fragments"): each piece's centre of gravity is the centre of the piece, not of the
// streak, 1–3 px off along it (the paper sensor in a 2°/s slew, 10 px streaks, frame 45 of
// the seeds: its noise is 14.7 ADU, Vega being in the field, and half its stars are 4–20 σ
// off; attitude/README.md).
//
// What is done, only when the frame is streaked (so static frames are untouched, bit for bit):
// 1. The frame's streaks are measured from its bright components (measure_streak_field):
//    the references are the max_references components of highest detection SNR, at least
//    reference_snr, neither saturated nor on the border. A cheap gate first: the second
//    moments of their pixel masks (closed form per run, no pixel read); a round star's mask
//    gives L_mask = √(12(λ₁ − λ₂)) ≈ 0–2 px, so frames whose median L_mask is below
//    min_length_sigma·1 px stop here. Otherwise the intensity-weighted moments of each
//    reference (background-subtracted, its component pixels): across-streak variance
//    s² = λ₂ (the PSF σ² + 1/12 px² of the pixel), streak tensor A = M − λ₂·I, which for a
//    Gaussian moved uniformly over a segment of length L along u is (L²/12)·u·uᵀ. The frame
//    is streaked when ≥ min_references references have a median L ≥ min_length_sigma·s.
//    References whose L is off the median by more than 40 % are dropped (blends, cosmic rays).
//    The streak at a point (at()): the mean tensor of the `neighbours` nearest references,
//    recomputed without those whose direction differs by > 15° from that mean (so a roll,
//    which turns the streaks across the field, is followed), and L, u from its eigenvectors.
// 2. Fragments are merged (union-find over pairs): two components whose centres of gravity
//    lie on one line along the local direction (across offset ≤ across_tolerance_sigma·s) and
//    whose pixels together span no more along it than one streak,
//      extent(i ∪ j) ≤ L + 2·length_slack_sigma·s + 1 px
//    (a streak's pixels reach ≈ 2 s beyond the segment's ends at the threshold). A group that
//    is longer than that as a whole is not merged. Two stars aligned along the streaks at
//    centre distance D > L span ≥ D + L: never merged while D + L > L + 2·slack·s + 1.
//    Saturated components are left alone (neither merged nor re-centred).
// 3. Each merged group, and each component shorter than a whole streak (whole_extent_sigma),
//    is re-centred by a streak-weighted centre of
//    gravity (streak_weighted_centroid): weights W = P(a)·exp(−t²/2s²) with
//    P(a) = Φ((a + L/2)/s) − Φ((a − L/2)/s), a along and t across the local direction, from
//    the current centre, over the pixels with |a| ≤ L/2 + 3s, |t| ≤ 3s, iterated to its fixed
//    point (for a streak symmetric about its centre the fixed point is the centre, whatever
//    mismatch in L or s; from a fragment at one end the plain step moves half the remaining
//    offset per iteration, so a Newton step on the same sums is taken where well
//    conditioned). The point keeps the pixels outside the fragments too: the parts of the
//    streak below the threshold pull it to the centre. Uncertainty: linear propagation of
//    the pixel noise (and the background level's error) through the fixed point, as the IWCoG
//    does (centroid.h). Flux: the background-subtracted sum over the same pixels.
// 4. The blend flag is re-tested (retest_blends) for the components of a streaked frame.
// Flags: re-centred points carry kFlagStreak (centroid from the streak model) with
// streak_length / streak_angle = the local L and direction; merged ones also kFlagMerged.
// In kStreak centroid mode only the merging is done (the group's pixels go to the streak fit).
//
// Measured, the paper sensor in a 2°/s slew (10 px streaks), 8 seeds × 60 frames, points
// matched to the truth streak they lie on (within 2.5 px across, L/2 + 3 px along), errors
// against the exposure-averaged truth position (before → after; tools/streak_census.py):
//   stars giving ≥ 2 points: 8 (16 points, RMS 2.3–2.9 px; 1.0 ± 0.8 per seed, all in the
//   noisy frames: 45 has σ 14.7 ADU with Vega in the field) → 0; points 21,361 → 21,353,
//   stars found unchanged (21,353); V 5.5–6.1: RMS 0.268 → 0.216 px, > 1 px off 125 → 80 (the
//   rest mostly streaks cut by the image border, whose truth is the whole path's centre);
//   V > 5 non-border points > 1 px off with no flag 62 → 0 (17 re-centred ones remain > 1 px);
//   error > 4 σ 870 → 699; points flagged blended 1995 → 158 (the re-test; of the 264 points
//   with two true stars within 6 px, 19 were flagged before and 17 are now). Attitude
//   (`startrail attitude` + `evaluate attitude`, mean ± SD over seeds): cross-boresight
//   measured / predicted 2.77 ± 1.52 → 2.23 ± 0.75, roll 1.23 ± 0.25 → 1.03 ± 0.21; RMS
//   cross-boresight 0.94 ± 0.52″ → 0.77 ± 0.25″, roll 2.51 ± 0.52″ → 2.10 ± 0.43″ (left out
//   as flagged 1995 → 158 stars, unresolved 713 → 775, outliers 213 → 188). Most of the gain
//   is frame 45 (error per seed 16.0, 3.5, 0.7, 4.2, 8.2, 4.9, 4.9, 3.4″ → 6.1, 6.5, 3.3, 3.2,
//   2.1, 1.9, 8.8, 3.4″); without it the ratio is 1.65 ± 0.25 → 1.59 ± 0.22 (RMS 0.516″ →
//   0.491″; merging and re-centring alone: 1.65 ± 0.19). What keeps frame 45 off is not its
//   faint stars: Vega's point (σ 0.002 px, 0.01 px from the truth) pulls the fit — without
//   that one point its error is 6.1 → 3.1, 3.3 → 0.9, 8.8 → 1.0″ (seeds 1, 3, 7). Not the
//   point (error / σ RMS 1.12 over the 8 seeds) nor the catalog: the identifier's focal
//   length was an unweighted fit and Vega, 680 px from the centre, pinned the attitude to
//   its error (attitude/focal_attitude.h; with the joint weighted fit: 1.00 ± 0.19).
// Other options on the same slew (seed 1, 60 frames; fragmented stars, RMS px, points > 1 px):
// --filter none 35, 0.494, 138 → 0, 0.193, 28; --method iwcog 2, 0.322, 65 → 0, 0.265, 40;
// gauss 2, 0.323, 65 → 0, 0.265, 44; streak (merging only) 2, 0.173, 11 → 0, 0.155, 8.
// Slower slews: 1°/s (4.8 px streaks, 2 seeds) RMS 0.180 → 0.178 px; 0.5°/s (2.4 px) and the
// presets' own motion (≤ 0.3 px) stay below the gate: output identical.
// Static frames: the gate stops the path (the paper preset, 20 frames, and LOST's static
// frames: identical output bit for bit; streak_fragments_test.cc); it costs 1.4 µs on the
// bench frame (BM_StreakGateStatic), ≈ 0.15 % of the extraction. A streaked 1024² frame
// (bench_extract, 60 streaks of 10 px) pays 0.29 ms more CPU (1.59 vs 1.30 ms, medians of
// 10 interleaved runs, BM_ExtractCogStreaked vs BM_ExtractCogStreakedNoStreaks, load ≈ 3).
// LOST's smeared lost_1.png: 19 → 18 points, RMS distance to its truth 1.17 → 0.91 px (a
// 4.1 px-off fragment merged), blended 1 → 0; `startrail solve` of it now
// gives (151.0016, 30.0000, −10.007) against LOST's truth (151, 30, −10 in our roll); the
// attitude README's (151.0050, 29.9987, −10.032) is from older code, not a same-code comparison.
// Not done: a second detection pass with a line filter along the streak (streaks too faint
// for the PSF filter are still missed), a flux-consistency test in the merge.
#include <cstdint>
#include <vector>

#include "startrail/extract/centroid.h"
#include "startrail/extract/detection.h"
#include "startrail/image/image.h"

namespace startrail {

struct StreakFragmentOptions {
  bool enabled = true;            // off: every component is centroided on its own
  double reference_snr = 20.0;    // detection SNR (σ of the thresholded image) of a reference
  int max_references = 32;        // at most that many references (the highest SNR)
  int min_references = 3;         // fewer: the frame is not treated as streaked
  double min_length_sigma = 3.0;  // streaked when the median L ≥ this × the across σ s
  int neighbours = 5;             // references averaged for the local streak
  double across_tolerance_sigma = 1.5;  // merge: across offset of the two centres, in s
  double length_slack_sigma = 2.0;      // merge: allowed reach beyond each end, in s
  // Which points are re-centred: a merged group, and a component whose pixels span less
  // than L + whole_extent_sigma·s along the streak (a piece, or a faint streak cut by the
  // threshold). A longer one is a whole streak; it keeps its centroid method's estimate,
  // which is at the streak's centre already. Re-centring those too was measured and is not
  // worth it: under photon noise the centre of gravity is the better estimator (a 40000 e⁻
  // 10 px streak, photon + 11 e⁻ background noise: 0.020 px RMS vs 0.031 weighted); under
  // the paper's white noise the weighted one is better (median error V < 3: 0.0054 →
  // 0.0037 px) but the slew's attitude errors do not follow (cross-boresight RMS without
  // frame 45: 0.516″ → 0.534″) while its smaller σ lowers the predicted error 0.312″ →
  // 0.261″, so measured / predicted worsens (1.65 → 2.04).
  double whole_extent_sigma = 2.0;
  // Blend flag (detection.h: a second local maximum with a dip on the way) re-tested: in a
  // streaked frame the noise along one streak makes such maxima (95 % of the slew's blended
  // points have no second true star within 12 px). Cleared when every maximum that counted
  // lies on the streak (across ≤ across_tolerance_sigma·s, along ≤ L/2 + s from the centre)
  // and the pixels span no more than one streak (as for merging).
  bool retest_blends = true;
  int max_iterations = 40;     // of the streak-weighted centroid
  double tolerance_px = 1e-3;  // its convergence, pixels
};

// The local streak: unit direction (ux, uy), length L (px), across σ s (px).
struct LocalStreak {
  double ux = 1, uy = 0;
  double length = 0;
  double sigma = 1;
  double angle() const;  // radians from +x toward +y, in (−π/2, π/2]
};

struct StreakReference {
  double x = 0, y = 0;               // intensity centre of gravity, px
  double axx = 0, axy = 0, ayy = 0;  // streak tensor A = M − λ₂·I, px²
  double length = 0;                 // √(12·λ₁(A)), px
  double sigma = 0;                  // √λ₂, px
};

struct StreakField {
  bool streaked = false;
  double length = 0;       // median L of the references, px (0 when not measured)
  double sigma = 0;        // median across σ s, px
  double mask_length = 0;  // median L of the references' pixel masks (the gate), px
  std::vector<StreakReference> references;  // kept references (empty when not streaked)
  // The streak at (x, y) (see the header); needs streaked.
  LocalStreak at(double x, double y, int neighbours) const;
};

// Step 1. Cheap on a static frame: the mask moments of ≤ max_references components.
StreakField measure_streak_field(const Image& image, const std::vector<Component>& components,
                                 const StreakFragmentOptions& options = {});

// One result of the streak-weighted centroid (step 3).
struct StreakCentroid {
  bool ok = false;  // false: no positive weighted flux, runaway, or no convergence
  double x = 0, y = 0, flux = 0, sigma_xy = 0;
  int iterations = 0;
};
// From the start (x0, y0), with the component's background level, noise and level error
// (Component fields) and the gain (0: background noise only).
StreakCentroid streak_weighted_centroid(const Image& image, double x0, double y0,
                                        const LocalStreak& streak, double background,
                                        double pixel_noise, double level_error, double gain,
                                        const StreakFragmentOptions& options = {});

// Step 2: groups of component indices, each a streak's fragments (most are one component),
// in the order of their first member. Saturated components stay alone.
// centres: each component's centre of gravity (x, y), as computed by the caller.
std::vector<std::vector<int>> group_streak_fragments(const std::vector<Component>& components,
                                                     const std::vector<double>& centre_x,
                                                     const std::vector<double>& centre_y,
                                                     const StreakField& field,
                                                     const StreakFragmentOptions& options = {});

// True when every secondary maximum that makes c blended (detection.h's definition: ≥ sigma_k
// noise σ above the background, ≥ min_separation px from the brightest) lies on the streak
// through (cx, cy) (see retest_blends), and c's pixels span no more than one streak.
bool streak_explains_maxima(const Image& image, const Component& c, double cx, double cy,
                            const LocalStreak& streak, double sigma_k, double min_separation,
                            const StreakFragmentOptions& options = {});

// Extent of a component's pixels along the unit direction (ux, uy), px (run ends + 1 px).
double along_extent_px(const Component& c, double ux, double uy);

// The union of the components' pixels as one component (runs sorted by row then column,
// bounding box, pixel count; peak, background, noise and flags from the brightest member).
Component merge_components(const std::vector<Component>& components, const std::vector<int>& group);

}  // namespace startrail
