#!/usr/bin/env bash
# End-to-end: startrail database → simulate --points-only → attitude → evaluate attitude, then
# solve on LOST's PNG frames and the two real TIFFs (skipped, saying so, when absent), and
# bad input.
# Usage: attitude.sh <startrail-binary> <scratch-dir> <shared-dir>
set -u
bin="$1"
dir="$2"
shared="${3:-}"
rm -rf "$dir"
mkdir -p "$dir"
fail() { echo "FAIL: $*" >&2; exit 1; }
if [ ! -f /usr/share/stellarium/stars/default/stars_0_0v0_8.cat ] && [ -z "${STARTRAIL_CATALOG_DIR:-}" ]; then
  echo "SKIP: Stellarium catalog not installed"; exit 77
fi

# A 20.1° database (the paper's camera) at V < 6.5.
"$bin" database --fov-deg 20.116 --mag 6.5 --out "$dir/db20.bin" > "$dir/db.txt" \
  || fail "database exited non-zero"
grep -q "patterns" "$dir/db.txt" || fail "database summary missing"

# 40 frames of simulated star points (4 Hz, physical noise), solved as a sequence.
"$bin" simulate --preset zy3-physical --points-only --frames 40 --seed 5 --out "$dir/sim" > /dev/null \
  || fail "simulate exited non-zero"
"$bin" attitude "$dir/sim/points.csv" --camera "$dir/sim/scenario.json" --database "$dir/db20.bin" \
  --out "$dir/att.csv" > "$dir/att.txt" 2> "$dir/att.err" || { cat "$dir/att.err"; fail "attitude exited non-zero"; }
head -1 "$dir/att.csv" | grep -q '^frame,time_s,q0,q1,q2,q3,matched,status,residual_arcsec,mode,sigma_cross_arcsec,sigma_roll_arcsec' \
  || fail "attitude.csv header: $(head -1 "$dir/att.csv")"
[ "$(grep -c ',solved,' "$dir/att.csv")" -eq 40 ] || fail "not all 40 frames solved"
grep -q ',tracking,' "$dir/att.csv" || fail "no frame solved by tracking"
"$bin" evaluate attitude "$dir/att.csv" --truth "$dir/sim/truth_frames.csv" --json > "$dir/eval.txt" \
  || fail "evaluate attitude exited non-zero"
cat "$dir/eval.txt"
tail -1 "$dir/eval.txt" | python3 -c '
import json, sys
j = json.loads(sys.stdin.read())
assert j["fraction_solved"] == 1.0, j
assert j["cross_boresight_arcsec"]["rms"] < 2.0, j   # σ ≈ 0.3″ predicted
assert j["roll_arcsec"]["rms"] < 8.0, j              # σ ≈ 1.7″ predicted
assert j["wrong_over_1deg"] == 0, j
' || fail "attitude accuracy out of bounds"

# The attitude CSV carries each frame's camera (camera_refined, focal_px, cx_px, cy_px, k1,
# k2) and the stars the final fit left out (dropped_*): the default --refine focal fits the
# focal length only, the principal point stays the image centre.
python3 - "$dir/att.csv" <<'PY' || fail "attitude.csv camera / dropped columns"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert list(rows[0].keys())[-1] == "reason", rows[0].keys()
for r in rows:
    assert r["camera_refined"] == "focal", r
    assert float(r["cx_px"]) == 511.5 and float(r["cy_px"]) == 511.5 and float(r["k1"]) == 0, r
    assert abs(float(r["focal_px"]) / 2886.67 - 1) < 1e-3, r
    for k in ("dropped_unresolved", "dropped_flagged", "dropped_outliers"):
        assert int(r[k]) >= 0, r
PY
# A lens with k1 = -0.1 and the principal point at (523.5, 503.5) px, solved from the nominal
# camera with --refine focal+center+k1: the CSV's refined camera is the true one.
python3 -c '
import json, sys
j = json.load(open(sys.argv[1]))
j["camera"].update(k1=-0.1, cx=523.5, cy=503.5)
json.dump(j, open(sys.argv[2], "w"))' "$dir/sim/scenario.json" "$dir/lens.json"
"$bin" simulate --config "$dir/lens.json" --points-only --frames 10 --seed 9 --out "$dir/lens" > /dev/null \
  || fail "simulate (lens) exited non-zero"
"$bin" attitude "$dir/lens/points.csv" --camera "$dir/sim/scenario.json" --database "$dir/db20.bin" \
  --refine focal+center+k1 --out "$dir/att_lens.csv" --quiet || fail "attitude --refine exited non-zero"
python3 - "$dir/att_lens.csv" <<'PY' || fail "refined camera not in attitude.csv"
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["status"] == "solved"]
assert len(rows) == 10, len(rows)
for r in rows:
    assert r["camera_refined"] == "focal+center+k1", r
    # sigma ~ 0.008 in k1 and ~ 2 px in the centre (attitude/README.md)
    assert abs(float(r["k1"]) + 0.1) < 0.03, r
    assert abs(float(r["cx_px"]) - 523.5) < 8 and abs(float(r["cy_px"]) - 503.5) < 8, r
PY

# --use-corrected reads x_corr, y_corr: x, y are spoilt by 40 px, the corrected columns hold
# the points; every frame must still solve.
awk -F, 'NR == 1 { print "trajectory," $0 ",x_corr,y_corr,sigma_corr,status"; next }
  { xc = $3; yc = $4; $3 = $3 + 40; $4 = $4 - 40; OFS = ","; $1 = $1; print NR - 1 "," $0 "," xc "," yc ",0,corrected" }' \
  "$dir/sim/points.csv" > "$dir/corrected.csv"
"$bin" attitude "$dir/corrected.csv" --use-corrected --camera "$dir/sim/scenario.json" \
  --database "$dir/db20.bin" --out "$dir/att_corr.csv" --quiet || fail "attitude --use-corrected exited non-zero"
[ "$(grep -c ',solved,' "$dir/att_corr.csv")" -eq 40 ] || fail "--use-corrected: not all frames solved"

# A camera.json (no time, no orbit: mean places, epoch given) solves the same frames to within
# the aberration (≤ 30″).
cat > "$dir/camera.json" <<'JSON'
{"format": "startrail.camera", "version": 1, "focal_length_mm": 43.3, "pixel_pitch_mm": 0.015,
 "width": 1024, "height": 1024}
JSON
"$bin" attitude "$dir/sim/points.csv" --camera "$dir/camera.json" --epoch 2016.5 \
  --database "$dir/db20.bin" --out "$dir/att_cam.csv" --quiet || fail "attitude with camera.json exited non-zero"
"$bin" evaluate attitude "$dir/att_cam.csv" --truth "$dir/sim/truth_frames.csv" --json | tail -1 | python3 -c '
import json, sys
j = json.loads(sys.stdin.read())
assert j["fraction_solved"] == 1.0 and j["cross_boresight_arcsec"]["max"] < 30, j
' || fail "camera.json attitude out of bounds"

# Noise-free mid-exposure points: the attitude is exact up to float rounding (aberration and
# proper motion both modelled).
"$bin" attitude "$dir/sim/points_true.csv" --camera "$dir/sim/scenario.json" --database "$dir/db20.bin" \
  --out "$dir/att_true.csv" --quiet || fail "attitude (true points) exited non-zero"
"$bin" evaluate attitude "$dir/att_true.csv" --truth "$dir/sim/truth_frames.csv" --json | tail -1 | python3 -c '
import json, sys
j = json.loads(sys.stdin.read())
assert j["total_arcsec"]["max"] < 0.05, j
' || fail "true points do not give the true attitude"

# Bad input: missing column, exit 1 and no output.
printf 'frame,x,y\n0,1,2\n' > "$dir/bad.csv"
"$bin" attitude "$dir/bad.csv" --camera "$dir/sim/scenario.json" --database "$dir/db20.bin" \
  --out "$dir/bad_out.csv" 2> "$dir/bad.err"
[ $? -eq 1 ] || fail "bad points: exit status not 1"
[ ! -e "$dir/bad_out.csv" ] || fail "bad points: output written"
"$bin" solve "$dir/bad.csv" --fov-deg 20 --database "$dir/db20.bin" 2> /dev/null
[ $? -eq 1 ] || fail "solve of a non-image: exit status not 1"

# LOST's frames (8-bit PNG, one with straight smears): RA/Dec within 0.01°, roll (LOST's
# convention is the opposite sign of ours) within 0.1°.
if [ -n "$shared" ] && [ -f "$shared/data/lost/lost_0.png" ]; then
  for spec in "0 150 30 -10" "1 151 30 -10" "2 220 -45 -70"; do
    set -- $spec
    "$bin" solve "$shared/data/lost/lost_$1.png" --fov-deg 20 --database "$dir/db20.bin" --json \
      > "$dir/lost_$1.txt" || fail "solve lost_$1 exited non-zero"
    tail -1 "$dir/lost_$1.txt" | python3 -c "
import json, sys
j = json.loads(sys.stdin.read())
assert j['solved'], j
assert abs(j['ra_deg'] - $2) < 0.01 and abs(j['dec_deg'] - $3) < 0.01, j
assert abs(j['roll_deg'] - ($4)) < 0.1, j
" || fail "lost_$1 solved wrongly: $(tail -1 "$dir/lost_$1.txt")"
  done
else
  echo "note: ../shared/data/lost not found; LOST frames skipped"
fi

# Real night-sky frames (11.4° field): solved, confidently, with a field within 2 % of the
# given one.
if [ -n "$shared" ] && [ -f "$shared/data/real/2019-07-29T204726_Alt40_Azi45_Try1.tiff" ]; then
  "$bin" database --fov-deg 11.4 --mag 7 --epoch 2019.57 --out "$dir/db11.bin" > /dev/null \
    || fail "database 11.4 exited non-zero"
  for f in "$shared"/data/real/*.tiff; do
    "$bin" solve "$f" --fov-deg 11.0 --database "$dir/db11.bin" --epoch 2019.57 --json \
      > "$dir/real.txt" || fail "solve $f exited non-zero"
    tail -1 "$dir/real.txt" | python3 -c "
import json, sys
j = json.loads(sys.stdin.read())
assert j['solved'] and j['matched'] >= 10 and j['false_match_bound'] < 1e-6, j
assert abs(j['fov_deg'] - 11.42) < 0.25, j
# The default --refine focal+center+k1 frees k1 on both (the lens' pincushion, > 9 σ) and
# lowers the residual.
c = j['camera']
assert 'k1' in c['refined'] and c['k1'] > 0 and c['rms_after_px'] < c['rms_before_px'], c
" || fail "real frame $f: $(tail -1 "$dir/real.txt")"
  done
  # The field stated 10 % low (11.4° → 10.26°): solved, by solve's default ±12 % (±7 %
  # before: not solved), with the right field.
  "$bin" solve "$f" --fov-deg 10.26 --database "$dir/db11.bin" --epoch 2019.57 --json \
    | tail -1 | python3 -c "
import json, sys
j = json.loads(sys.stdin.read())
assert j['solved'] and abs(j['fov_deg'] - 11.42) < 0.25, j
" || fail "solve with the field stated 10 % low"
  # --refine none trusts the camera's focal length, so it needs the right field (the lens's
  # 11.43°), not the 4 % wrong one the refinement copes with (lost-in-space's 4-star
  # estimate of it used to be kept: a bug, not a feature).
  "$bin" solve "$f" --fov-deg 11.43 --database "$dir/db11.bin" --epoch 2019.57 --refine none \
    --json | tail -1 | python3 -c "
import json, sys
j = json.loads(sys.stdin.read())
assert j['solved'] and j['camera']['refined'] == 'none', j
" || fail "solve --refine none"
  # Everything asked on the last frame (Alt60, 18 stars): k3 and tangential refused by the
  # counts (need 60 and 20), with notes; the JSON has k3, p1, p2 and the held-out check.
  "$bin" solve "$f" --fov-deg 11.0 --database "$dir/db11.bin" --epoch 2019.57 \
    --refine focal+center+k1+k2+k3+tangential --holdout 3 --json | tail -1 | python3 -c "
import json, sys
j = json.loads(sys.stdin.read())
c = j['camera']
assert j['solved'] and 'k1' in c['refined'], c
assert 'k3' not in c['refined'] and 'tangential' not in c['refined'], c
assert any(n.startswith('tangential distortion fixed') for n in c['notes']), c
assert c['k3'] == 0 and c['p1'] == 0 and c['p2'] == 0 and c['sigma_p1'] is None, c
h = c['holdout']
assert h['repeats'] == 3 and h['folds'] == 2 and h['fits'] == 6 and 0.02 < h['rms_px'] < 1, h
" || fail "solve --refine with k3, tangential and --holdout"
  "$bin" solve "$f" --fov-deg 11.0 --refine focal+k3 > /dev/null 2>&1
  [ $? -eq 2 ] || fail "solve --refine focal+k3: exit status not 2"
else
  echo "note: ../shared/data/real not found; real frames skipped"
fi

# Unsolvable: only false stars → solved false, reason, exit 0.
python3 -c '
import random
random.seed(1)
print("frame,time_s,x,y,flux")
for i in range(30): print("0,0,%.2f,%.2f,%.1f" % (random.uniform(0,1023), random.uniform(0,1023), random.uniform(1,100)))
' > "$dir/noise.csv"
"$bin" attitude "$dir/noise.csv" --camera "$dir/sim/scenario.json" --database "$dir/db20.bin" \
  --out "$dir/noise_att.csv" --quiet || fail "attitude on noise exited non-zero"
grep -q ',no_solution,' "$dir/noise_att.csv" || fail "noise frame was solved"
echo "attitude e2e: OK"
