#!/usr/bin/env bash
# End to end: `startrail experiment paper` on tiny settings (2 seeds, 25 frames) writes the
# paper's Tables 1-2 equivalents and summary.json with mean/std over seeds; `experiment sweep`
# (1 seed, 12 frames) its attitude rows and columns, and without them with --no-attitude;
# `evaluate corrected` grades a corrected file per status; bad input exits 1 and writes nothing.
set -euo pipefail
bin=$1 scratch=$2
[ -d /usr/share/stellarium/stars/default ] || { echo "SKIP: stellarium-data not installed"; exit 77; }
rm -rf "$scratch" && mkdir -p "$scratch"
"$bin" experiment paper --seeds 2 --frames 25 --min-fit-points 20 --quiet \
  --out "$scratch/exp" > "$scratch/stdout.txt"
for f in table1.csv table2.csv summary.json report.md report.html; do
  [ -s "$scratch/exp/$f" ] || { echo "missing $f"; exit 1; }
done
grep -q "RMS before" "$scratch/stdout.txt"
# report.html (written before the folder is committed): the experiments section has its plot.
grep -q '<section id="experiments" class="shown">' "$scratch/exp/report.html"
grep -q '<section id="experiment-attitude" class="shown">' "$scratch/exp/report.html"
if grep -q 'class="missing"\|Not shown' "$scratch/exp/report.html"; then
  echo "an experiment folder's report lists sections it has no files for"; exit 1
fi
python3 - "$scratch/exp" <<'PY'
import csv, json, sys
d = sys.argv[1]
s = json.load(open(f"{d}/summary.json"))
assert s["format"] == "startrail.experiment-summary" and s["version"] == 1, s
assert s["seeds"] == 2 and s["frames"] == 25, s
for k in ("rms_before_px", "rms_after_px", "fraction_corrected"):
    assert set(s[k]) >= {"mean", "std", "seeds"}, (k, s[k])
assert 0 <= s["fraction_corrected"]["mean"] <= 1
rows = list(csv.DictReader(open(f"{d}/table2.csv")))
assert {r["seed"] for r in rows} == {"1", "2"}, rows[:2]
assert {r["method"] for r in rows} == {"ellipsoid", "ellipsoid-w31", "kinematic"}
head = open(f"{d}/table1.csv").readline().strip().split(",")
for c in ("x_true", "y_true", "x_before", "y_before", "x_after_ellipsoid", "us_per_point_ellipsoid"):
    assert c in head, (c, head)
# Tables 6-7: attitude before / after per method, the true positions give the true attitude.
a = s["attitude"]
assert a["enabled"] and a["database_builds"] == 1, a.get("database_builds")
assert a["variants"] == ["uncorrected", "ellipsoid", "ellipsoid-w31", "kinematic",
                         "true-positions"], a["variants"]
for v in a["variants"]:
    st = a["by_dataset"]["paper"][v]
    assert st["fraction_solved"]["mean"] == 1, (v, st["fraction_solved"])
    assert set(st["cross_rms_arcsec"]) >= {"mean", "std", "seeds"}
assert a["by_dataset"]["paper"]["true-positions"]["total_rms_arcsec"]["mean"] < 0.01
t6 = list(csv.DictReader(open(f"{d}/table6.csv")))
assert len(t6) == 2 * 25, len(t6)
assert all(float(r["err_from_true_points_arcsec"]) < 0.01 for r in t6)
for c in ("q0_true", "q0_before", "roll_after_kinematic_arcsec", "cross_after_ellipsoid_arcsec"):
    assert c in t6[0], c
t7 = list(csv.DictReader(open(f"{d}/table7.csv")))
assert [r["method"] for r in t7] == ["ellipsoid", "ellipsoid-w31", "kinematic", "true-positions"]
for c in ("q0_before_mean", "q0_after_mean", "q_reduction_percent", "roll_rms_change_arcsec_mean"):
    assert c in t7[0], c
print("experiment ok:", s["rms_before_px"], s["rms_after_px"])
PY
grep -q "attitude before vs after correction" "$scratch/exp/report.md"
# evaluate corrected on the demo's corrected file.
"$bin" demo --out "$scratch/demo" --frames 12 --seed 3 > /dev/null
"$bin" evaluate corrected "$scratch/demo/corrected.csv" --truth "$scratch/demo/simulated/truth_stars.csv" \
  --json "$scratch/eval.json" > "$scratch/eval.txt"
grep -q "^all " "$scratch/eval.txt"
grep -q "paper" "$scratch/eval.txt"
python3 -c "import json,sys; j=json.load(open(sys.argv[1])); assert j['format']=='startrail.correction-evaluation'; assert j['groups']['all']['before']['n']>0" "$scratch/eval.json"
# Bad input: a corrected file without x_corr → exit 1, no JSON written.
cut -d, -f1-13 "$scratch/demo/corrected.csv" > "$scratch/broken.csv"
if "$bin" evaluate corrected "$scratch/broken.csv" --truth "$scratch/demo/simulated/truth_stars.csv" \
  --json "$scratch/bad.json" 2> "$scratch/err.txt"; then exit 1; fi
grep -q "x_corr" "$scratch/err.txt"
[ ! -e "$scratch/bad.json" ]
# Bad option: zero seeds → exit 1, nothing written.
if "$bin" experiment paper --seeds 0 --out "$scratch/bad" 2> "$scratch/err.txt"; then exit 1; fi
[ ! -e "$scratch/bad" ]
# The sweep (5 noise levels, 1 seed, 12 frames, J = all) with the attitude: rows per level ×
# J × variant, the true positions give the true attitude; --no-attitude: the point columns only.
"$bin" experiment sweep --seeds 1 --frames 12 --min-fit-points 10 --fit-trajectories 0 --quiet \
  --out "$scratch/sweep" > "$scratch/sweep.txt"
grep -q "attitude before vs after correction" "$scratch/sweep/report.md"
"$bin" experiment sweep --seeds 1 --frames 12 --min-fit-points 10 --fit-trajectories 0 --quiet \
  --no-attitude --out "$scratch/sweep-off" > /dev/null
python3 - "$scratch/sweep" "$scratch/sweep-off" <<'PY'
import csv, json, sys
on, off = (list(csv.DictReader(open(f"{d}/sweep.csv"))) for d in sys.argv[1:3])
variants = ["uncorrected", "ellipsoid", "ellipsoid-w31", "kinematic", "true-positions"]
assert [r["method"] for r in on] == variants * 5, [r["method"] for r in on]
assert [r["method"] for r in off] == ["ellipsoid", "ellipsoid-w31", "kinematic"] * 5
point_cols = list(off[0].keys())
assert list(on[0].keys())[:len(point_cols)] == point_cols
assert "cross_rms_arcsec_mean" not in off[0] and "cross_rms_arcsec_mean" in on[0]
for c in ("roll_rms_arcsec_std", "cross_mean_arcsec_mean", "mean_abs_q2_mean", "fraction_solved_mean"):
    assert c in on[0], c
for r in on:
    if r["method"] == "true-positions":
        assert float(r["cross_rms_arcsec_mean"]) < 0.01, r["cross_rms_arcsec_mean"]
    if r["method"] in ("uncorrected", "true-positions"):
        assert r["rms_all_after_px_mean"] == "", r
    else:
        assert r["rms_all_after_px_mean"] != ""
# The same point statistics with and without the attitude.
for a, b in zip([r for r in on if r["method"] not in ("uncorrected", "true-positions")], off):
    assert all(a[c] == b[c] for c in point_cols), (a, b)
s = json.load(open(f"{sys.argv[1]}/summary.json"))
assert s["attitude"]["enabled"] and s["attitude"]["identifications"] == 5, s["attitude"]
assert "cross_rms_arcsec" in s["cells"][2]["attitude"]["uncorrected"]
assert not json.load(open(f"{sys.argv[2]}/summary.json"))["attitude"]["enabled"]
print("sweep ok")
PY
echo "e2e experiment ok"
