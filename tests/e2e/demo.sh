#!/usr/bin/env bash
# End to end: `startrail demo` on a few frames of the default scenario; the pipeline must
# find and track the bright stars and report accuracy against the truth.
set -euo pipefail
bin=$1 scratch=$2
[ -d /usr/share/stellarium/stars/default ] || { echo "SKIP: stellarium-data not installed"; exit 77; }
rm -rf "$scratch" && mkdir -p "$scratch"
"$bin" demo --out "$scratch/demo" --frames 12 --seed 3 > "$scratch/stdout.txt"
for f in points.csv tracks.csv corrected.csv attitude.csv attitude_kinematic.csv trail.png report.md \
  metrics.json simulated/truth_stars.csv \
  simulated/truth_frames.csv simulated/scenario.json simulated/frame_000011.fits; do
  [ -s "$scratch/demo/$f" ] || { echo "missing $f"; exit 1; }
done
grep -q "centroid RMS" "$scratch/stdout.txt"
python3 - "$scratch/demo/metrics.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
assert m["format"] == "startrail.demo-metrics", m
assert m["frames"] == 12
assert m["points"] >= 12, m                 # at least the brightest star in every frame
assert 0 < m["centroid_rms_px"] < 0.5, m     # sub-pixel centroids against truth
assert m["false_detections_per_frame"] < 1, m
assert m["trajectories"] >= 1, m
assert m["tracking_purity"] > 0.99, m
c = m["correction"]["ellipsoid"]               # the paper's model, fitted and applied
assert c["fit_trajectories"] >= 6 and not c["error"], c
assert 0 <= c["fraction_corrected"] <= 1, c
assert c["rms_all_before_px"] is not None and c["rms_all_after_px"] is not None, c
a = m["attitude"]                             # before / after correction, same stars
assert a["frames_identified"] == 12, a
assert set(a["variants"]) == {"uncorrected", "ellipsoid", "ellipsoid-w31", "kinematic",
                              "true-positions"}, a["variants"].keys()
assert a["variants"]["true-positions"]["total_rms_arcsec"] < 0.01, a["variants"]["true-positions"]
assert 0 < a["variants"]["uncorrected"]["cross_rms_arcsec"] < 5, a["variants"]["uncorrected"]
print("demo metrics ok:", {k: m[k] for k in ("points", "centroid_rms_px", "trajectories", "tracking_purity")})
PY
# Same seed, same bytes.
"$bin" demo --out "$scratch/demo2" --frames 12 --seed 3 > /dev/null
cmp "$scratch/demo/points.csv" "$scratch/demo2/points.csv"
cmp "$scratch/demo/simulated/frame_000005.fits" "$scratch/demo2/simulated/frame_000005.fits"
# Bad input: unknown preset → non-zero exit, nothing written.
if "$bin" demo --out "$scratch/bad" --preset nosuch 2> "$scratch/err.txt"; then exit 1; fi
grep -q "unknown preset" "$scratch/err.txt"
[ ! -e "$scratch/bad" ]
echo "e2e demo ok"
