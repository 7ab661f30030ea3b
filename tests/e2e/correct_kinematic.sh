#!/usr/bin/env bash
# End-to-end: simulate (points only) → track → kinematic correction, checked against the
# simulator's truth; bad inputs give exit 1 with a clear message and no output.
# Usage: correct_kinematic.sh <startrail-binary> <scratch-dir> <shared-dir>
set -u
bin="$1"
dir="$2"
rm -rf "$dir"
mkdir -p "$dir"
fail() { echo "FAIL: $*" >&2; exit 1; }

stel=${STARTRAIL_CATALOG_DIR:-/usr/share/stellarium/stars/default}
if [ ! -f "$stel/stars_0_0v0_8.cat" ]; then
  echo "SKIP: stellarium-data not installed (apt-get install --no-install-recommends stellarium-data)"
  exit 77
fi

# The paper's sensor, 120 frames, 5 dB, star points only.
"$bin" simulate --preset paper --frames 120 --points-only --seed 3 --out "$dir/sim" \
  > "$dir/sim.txt" 2>&1 || { cat "$dir/sim.txt"; fail "simulate failed"; }
"$bin" track "$dir/sim/points.csv" --out "$dir/tracks.csv" > /dev/null || fail "track failed"

"$bin" correct --method kinematic "$dir/tracks.csv" --camera "$dir/sim/scenario.json" \
  --out "$dir/corrected.csv" --rates "$dir/rates.csv" > "$dir/stdout.txt" 2> "$dir/stderr.txt" \
  || { cat "$dir/stderr.txt"; fail "correct --method kinematic exited non-zero"; }
grep -q "kinematic fit:" "$dir/stdout.txt" || fail "no summary printed"
head -1 "$dir/corrected.csv" | grep -q "x_corr,y_corr,sigma_corr,status$" || fail "corrected.csv columns"
head -1 "$dir/rates.csv" | grep -q "^frame,time_s,wx,wy,wz,sigma_wx" || fail "rates.csv columns"

# Against the truth: RMS error of the points before / after, and the rate.
python3 - "$dir" <<'PY' || fail "accuracy check"
import csv, math, sys
d = sys.argv[1]
def rows(p):  # readers skip '#' lines (DESIGN.md)
    return list(csv.DictReader(l for l in open(p) if not l.startswith("#")))
truth = {(int(r["frame"]), r["hip"]): (float(r["x_mid"]), float(r["y_mid"]))
         for r in rows(f"{d}/sim/truth_stars.csv")}
b = a = n = 0
statuses = set()
for r in rows(f"{d}/corrected.csv"):
    statuses.add(r["status"])
    if r["status"] != "corrected": continue
    t = truth.get((int(r["frame"]), r["hip"]))
    if t is None: continue
    b += (float(r["x"]) - t[0])**2 + (float(r["y"]) - t[1])**2
    a += (float(r["x_corr"]) - t[0])**2 + (float(r["y_corr"]) - t[1])**2
    n += 1
assert n > 100, n
b, a = math.sqrt(b / (2 * n)), math.sqrt(a / (2 * n))
print(f"points {n}: RMS before {b:.4f} px, after {a:.4f} px; statuses {sorted(statuses)}")
assert a < 0.3 * b, (b, a)
tf = {int(r["frame"]): r for r in rows(f"{d}/sim/truth_frames.csv")}
worst = 0
for r in rows(f"{d}/rates.csv"):
    t = tf[int(r["frame"])]
    w = [float(t[k]) for k in ("wx", "wy", "wz")]
    e = [float(r[k]) - w[i] for i, k in enumerate(("wx", "wy", "wz"))]
    worst = max(worst, math.sqrt(sum(x * x for x in e) / sum(x * x for x in w)))
print(f"worst relative rate error {worst:.5f}")
assert worst < 0.01, worst
PY

# A camera of another image size: exit 1, message, no output.
python3 - "$dir" <<'PY'
import json, sys
d = sys.argv[1]
s = json.load(open(f"{d}/sim/scenario.json"))
cam = dict(s["camera"], width=320, height=240)
cam.update({"format": "startrail.camera", "version": 1})
json.dump(cam, open(f"{d}/small_camera.json", "w"))
PY
"$bin" correct --method kinematic "$dir/tracks.csv" --camera "$dir/small_camera.json" \
  --exposure 0.1 --out "$dir/bad.csv" --rates "$dir/bad_rates.csv" 2> "$dir/err1.txt" > /dev/null
[ $? -eq 1 ] || fail "camera size mismatch: exit status not 1"
grep -q "does not match the data's image size" "$dir/err1.txt" || { cat "$dir/err1.txt"; fail "size mismatch message"; }
[ ! -e "$dir/bad.csv" ] && [ ! -e "$dir/bad_rates.csv" ] || fail "output written for bad input"

# One trajectory only: exit 1, clear message.
awk -F, 'NR == 1 || $1 == 1' "$dir/tracks.csv" > "$dir/one.csv"
"$bin" correct --method kinematic "$dir/one.csv" --camera "$dir/sim/scenario.json" --out "$dir/bad.csv" \
  2> "$dir/err2.txt" > /dev/null
[ $? -eq 1 ] || fail "one trajectory: exit status not 1"
grep -q "needs at least 2" "$dir/err2.txt" || { cat "$dir/err2.txt"; fail "one-trajectory message"; }
[ ! -e "$dir/bad.csv" ] || fail "output written for one trajectory"

# A camera file that is neither format: exit 1 naming the file.
echo '{"format": "something"}' > "$dir/odd.json"
"$bin" correct --method kinematic "$dir/tracks.csv" --camera "$dir/odd.json" --out "$dir/bad.csv" \
  2> "$dir/err3.txt" > /dev/null
[ $? -eq 1 ] || fail "odd camera: exit status not 1"
grep -q "odd.json" "$dir/err3.txt" || { cat "$dir/err3.txt"; fail "odd camera message"; }

# Usage error (no --camera): non-zero, no output.
if "$bin" correct --method kinematic "$dir/tracks.csv" --out "$dir/bad.csv" > /dev/null 2>&1; then
  fail "missing --camera accepted"
fi
[ ! -e "$dir/bad.csv" ] || fail "output written without --camera"

# The solver module (Ceres, loaded on the first fit) missing: exit 1 naming the path tried.
STARTRAIL_CERES_MODULE="$dir/no/libstartrail_ceres.so" "$bin" correct --method kinematic \
  "$dir/tracks.csv" --camera "$dir/sim/scenario.json" --out "$dir/bad.csv" 2> "$dir/err4.txt" > /dev/null
[ $? -eq 1 ] || fail "missing solver module: exit status not 1"
grep -q "$dir/no/libstartrail_ceres.so: no such file" "$dir/err4.txt" || { cat "$dir/err4.txt"; fail "missing module message"; }
[ ! -e "$dir/bad.csv" ] || fail "output written without the solver module"
echo "ok"
