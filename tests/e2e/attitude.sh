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
  # Parity: lost_0's points mirrored left-right (x -> 1023 - x, as the image flipped) are
  # solved by `attitude --parity auto` with mirrored = 1 and the un-mirrored image's attitude:
  # its boresight (the image centre: the principal point stays there with --refine focal)
  # within 0.01 deg of solve's RA/Dec of the PNG, and q within 30" of the un-mirrored
  # points' q. --parity normal refuses the mirrored points with a reason.
  "$bin" extract "$shared/data/lost/lost_0.png" --out "$dir/lost0_pts.csv" > /dev/null \
    || fail "extract lost_0 exited non-zero"
  head -1 "$dir/lost0_pts.csv" | grep -q '^frame,time_s,x,y,' || fail "points header: $(head -1 "$dir/lost0_pts.csv")"
  awk -F, 'BEGIN { OFS = "," } NR == 1 { print; next } { $3 = sprintf("%.6f", 1023 - $3); print }' \
    "$dir/lost0_pts.csv" > "$dir/lost0_mirrored.csv"
  cat > "$dir/lost_camera.json" <<'JSON'
{"format": "startrail.camera", "version": 1, "focal_length_mm": 29.0366, "pixel_pitch_mm": 0.01,
 "width": 1024, "height": 1024}
JSON
  for parity in normal auto; do
    for pts in lost0_pts lost0_mirrored; do
      "$bin" attitude "$dir/$pts.csv" --camera "$dir/lost_camera.json" --database "$dir/db20.bin" \
        --parity $parity --out "$dir/att_${pts}_$parity.csv" --quiet \
        || fail "attitude $pts --parity $parity exited non-zero"
    done
  done
  python3 - "$dir" "$dir/lost_0.txt" <<'PY' || fail "mirrored lost_0 points"
import csv, json, math, sys
d = sys.argv[1]
ref = json.loads(open(sys.argv[2]).read().splitlines()[-1])
def row(name):
    return list(csv.DictReader(open(f"{d}/att_{name}.csv")))[0]
def radec(r):
    w, x, y, z = (float(r[k]) for k in ("q0", "q1", "q2", "q3"))
    # Boresight in ICRS: the third row of the rotation ICRS -> camera.
    v = (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    return math.degrees(math.atan2(v[1], v[0])) % 360, math.degrees(math.asin(v[2]))
def angle_arcsec(a, b):
    dot = abs(sum(float(a[k]) * float(b[k]) for k in ("q0", "q1", "q2", "q3")))
    return math.degrees(2 * math.acos(min(1.0, dot))) * 3600
normal, mirrored = row("lost0_pts_auto"), row("lost0_mirrored_auto")
assert normal["status"] == "solved" and normal["mirrored"] == "0", normal
assert mirrored["status"] == "solved" and mirrored["mirrored"] == "1", mirrored
ra, dec = radec(mirrored)
assert abs(ra - ref["ra_deg"]) < 0.01 and abs(dec - ref["dec_deg"]) < 0.01, (ra, dec, ref)
assert angle_arcsec(normal, mirrored) < 30, angle_arcsec(normal, mirrored)
assert float(mirrored["false_match_bound"]) <= 1e-6, mirrored
refused = row("lost0_mirrored_normal")
assert refused["status"] == "no_solution" and refused["mirrored"] == "0" and refused["reason"], refused
same = row("lost0_pts_normal")
assert same["status"] == "solved" and same["mirrored"] == "0", same
# The normal-only search's bound is half auto's (two searches counted in auto).
assert abs(float(normal["false_match_bound"]) / float(same["false_match_bound"]) - 2) < 0.05, (normal, same)
PY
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

# Parity through `solve`: a simulated FITS frame flipped left-right (each row's samples
# reversed, standard library only) is solved with "mirrored": true, the image centre's RA/Dec
# and the roll of the un-mirrored frame (solve --help); flipped top-down (rows reversed: a
# mirror and a 180° turn) it is mirrored too, roll + 180°. --parity normal refuses the mirror
# (solved false, a reason, exit 0).
"$bin" simulate --preset zy3-physical --frames 1 --seed 3 --out "$dir/flip" > /dev/null \
  || fail "simulate (flip) exited non-zero"
python3 - "$dir/flip/frame_000000.fits" "$dir/flip" <<'PY' || fail "flipping the FITS frame"
import array, sys
data = open(sys.argv[1], "rb").read()
cards = []
while not cards or not cards[-1].startswith("END "):
    cards.append(data[len(cards) * 80:len(cards) * 80 + 80].decode("ascii"))
key = {c[:8].strip(): c[10:30].strip() for c in cards}
start = ((len(cards) * 80 + 2879) // 2880) * 2880
w, h, bpp = int(key["NAXIS1"]), int(key["NAXIS2"]), abs(int(key["BITPIX"])) // 8
assert bpp == 2, key["BITPIX"]
rows = [data[start + y * w * 2:start + (y + 1) * w * 2] for y in range(h)]
def mirror(r):
    a = array.array("H", r)
    a.reverse()
    return a.tobytes()
tail = data[start + h * w * 2:]
open(sys.argv[2] + "/mirror_x.fits", "wb").write(data[:start] + b"".join(map(mirror, rows)) + tail)
open(sys.argv[2] + "/mirror_y.fits", "wb").write(data[:start] + b"".join(reversed(rows)) + tail)
PY
for v in frame_000000 mirror_x mirror_y; do
  "$bin" solve "$dir/flip/$v.fits" --fov-deg 20.116 --database "$dir/db20.bin" --json \
    > "$dir/flip_$v.txt" || fail "solve $v exited non-zero"
done
"$bin" solve "$dir/flip/mirror_x.fits" --fov-deg 20.116 --database "$dir/db20.bin" --parity normal \
  --json > "$dir/flip_normal.txt" || fail "solve --parity normal exited non-zero"
grep -q '^parity: MIRRORED' "$dir/flip_mirror_x.txt" || fail "solve's text output does not say mirrored"
python3 - "$dir" <<'PY' || fail "solve of the flipped frames"
import json, sys
d = sys.argv[1]
j = {v: json.loads(open(f"{d}/flip_{v}.txt").read().splitlines()[-1])
     for v in ("frame_000000", "mirror_x", "mirror_y", "normal")}
ref, mx, my, refused = j["frame_000000"], j["mirror_x"], j["mirror_y"], j["normal"]
assert ref["solved"] and not ref["mirrored"] and ref["parities_tried"] == 1, ref
for m, droll in ((mx, 0), (my, 180)):
    assert m["solved"] and m["mirrored"] and m["parities_tried"] == 2, m
    assert abs(m["ra_deg"] - ref["ra_deg"]) < 0.01 and abs(m["dec_deg"] - ref["dec_deg"]) < 0.01, (m, ref)
    dr = (m["roll_deg"] - ref["roll_deg"] - droll + 180) % 360 - 180
    assert abs(dr) < 0.01, (dr, m["roll_deg"], ref["roll_deg"])
    assert m["false_match_bound"] <= 1e-6, m
assert not refused["solved"] and not refused["mirrored"] and refused["reason"], refused
assert refused["parity"] == "normal" and refused["parities_tried"] == 1, refused
PY
echo "attitude e2e: OK"
