#!/usr/bin/env bash
# End-to-end: simulate --points-only -> track -> fit -> correct (the ellipsoid model), the
# transfer case (a model of paper-0702 corrects paper-0712), determinism, and bad input
# (too few trajectories, NaN, wrong model format/version, image size, unknown method): exit
# status 1, a message naming the problem, no output file.
# Usage: fit_correct.sh <startrail-binary> <scratch-dir> <shared-dir>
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

# Star points of the paper's sensor, 240 frames; SNR 30 dB so that enough stars are detected
# to make >= 6 usable trajectories whatever the preset's geometry.
for p in paper paper-0702 paper-0712; do
  "$bin" simulate --preset "$p" --points-only --frames 240 --seed 5 --snr-db 30 \
    --out "$dir/sim-$p" > /dev/null 2> "$dir/sim.err" || { cat "$dir/sim.err"; fail "simulate $p"; }
  "$bin" track "$dir/sim-$p/points.csv" --out "$dir/tracks-$p.csv" -q 2> "$dir/track.err" ||
    { cat "$dir/track.err"; fail "track $p"; }
done
tracks="$dir/tracks-paper.csv"

# fit: report, model file, determinism.
"$bin" fit "$tracks" --out "$dir/model.json" > "$dir/fit.txt" 2> "$dir/fit.err" ||
  { cat "$dir/fit.err"; fail "fit exited non-zero"; }
grep -q "trajectories: [0-9]* used" "$dir/fit.txt" || { cat "$dir/fit.txt"; fail "no fit summary"; }
grep -q "cond_x" "$dir/fit.txt" || fail "fit report lacks the conditioning"
grep -q '"format": "startrail-ellipsoid-model"' "$dir/model.json" || fail "model format"
grep -q '"version": 1' "$dir/model.json" || fail "model version"
"$bin" fit "$tracks" --out "$dir/model2.json" -q || fail "second fit"
cmp -s "$dir/model.json" "$dir/model2.json" || fail "fit is not deterministic"
"$bin" fit "$tracks" --out "$dir/model3.json" --seed 9 --samples 50 -q || fail "fit --seed --samples"
cmp -s "$dir/model.json" "$dir/model3.json" && fail "--seed/--samples had no effect"

# correct: every input row once, the corrected-point columns, valid statuses.
"$bin" correct "$tracks" --model "$dir/model.json" --out "$dir/corrected.csv" \
  > "$dir/correct.txt" 2> "$dir/correct.err" || { cat "$dir/correct.err"; fail "correct exited non-zero"; }
head -1 "$dir/corrected.csv" | grep -q "^trajectory,frame,time_s,x,y,.*,hip,x_corr,y_corr,sigma_corr,status$" ||
  fail "corrected.csv header: $(head -1 "$dir/corrected.csv")"
[ "$(wc -l < "$dir/corrected.csv")" -eq "$(wc -l < "$tracks")" ] || fail "row count differs from tracks"
awk -F, 'NR > 1 { s = $NF; if (s != "corrected" && s != "no_candidate" && s != "not_fitted") { print "bad status " s; exit 1 }
  if (s == "corrected") { n++; dx = $14 - $4; dy = $15 - $5; if (dx > 2 || dx < -2 || dy > 2 || dy < -2) { print "moved beyond epsilon"; exit 1 } }
  else if ($14 != $4 || $15 != $5) { print "uncorrected point moved"; exit 1 } }
  END { if (n < 1) { print "nothing corrected"; exit 1 } }' "$dir/corrected.csv" || fail "corrected.csv content"
grep -q "corrected: *[0-9]" "$dir/correct.txt" || { cat "$dir/correct.txt"; fail "no correct summary"; }
"$bin" correct "$tracks" --model "$dir/model.json" --out "$dir/windowed.csv" --window 41 -q ||
  fail "correct --window"

# update: fit on the first half, update with the second: a model of all trajectories.
"$bin" fit "$dir/tracks-paper-0702.csv" --out "$dir/m0702.json" -q || fail "fit 0702"
"$bin" fit "$dir/tracks-paper-0712.csv" --update "$dir/m0702.json" --out "$dir/m-both.json" \
  > "$dir/update.txt" || fail "fit --update"
grep -q "updated" "$dir/update.txt" || fail "no update report"

# Transfer: the 0702 model corrects the 0712 tracks (the paper's epsilon on real data).
"$bin" correct "$dir/tracks-paper-0712.csv" --model "$dir/m0702.json" --epsilon 15 \
  --out "$dir/transfer.csv" -q || fail "transfer correct"
[ "$(wc -l < "$dir/transfer.csv")" -eq "$(wc -l < "$dir/tracks-paper-0712.csv")" ] || fail "transfer rows"

# Bad input: exit 1, message, no output.
expect_bad() {  # expect_bad <output-file> <message-regex> <command...>
  local out="$1" msg="$2"
  shift 2
  "$@" > /dev/null 2> "$dir/bad.err"
  local rc=$?
  [ "$rc" -eq 1 ] || { cat "$dir/bad.err"; fail "exit $rc (want 1): $*"; }
  grep -Eq "$msg" "$dir/bad.err" || { cat "$dir/bad.err"; fail "message lacks '$msg': $*"; }
  [ ! -e "$out" ] || fail "output written despite the error: $*"
}
awk -F, 'NR == 1 || $1 <= 3' "$tracks" > "$dir/few.csv"
expect_bad "$dir/few.json" "at least 6 usable trajectories" "$bin" fit "$dir/few.csv" --out "$dir/few.json"
awk -F, 'BEGIN { OFS = "," } NR == 3 { $4 = "nan" } { print }' "$tracks" > "$dir/nan.csv"
expect_bad "$dir/nan.json" "nan.csv:3" "$bin" fit "$dir/nan.csv" --out "$dir/nan.json"
sed 's/startrail-ellipsoid-model/startrail-kinematic-model/' "$dir/model.json" > "$dir/other.json"
expect_bad "$dir/o.csv" "format is" "$bin" correct "$tracks" --model "$dir/other.json" --out "$dir/o.csv"
sed 's/"version": 1/"version": 7/' "$dir/model.json" > "$dir/v7.json"
expect_bad "$dir/v.csv" "version 7 is not supported" "$bin" correct "$tracks" --model "$dir/v7.json" --out "$dir/v.csv"
expect_bad "$dir/s.csv" "does not match the model's 1024 x 1024" \
  "$bin" correct "$tracks" --model "$dir/model.json" --out "$dir/s.csv" --width 2048 --height 2048
awk -F, 'BEGIN { OFS = "," } NR > 1 { $4 = $4 + 3000 } { print }' "$tracks" > "$dir/big.csv"
expect_bad "$dir/b.csv" "outside the model's 1024 x 1024 image" \
  "$bin" correct "$dir/big.csv" --model "$dir/model.json" --out "$dir/b.csv"
expect_bad "$dir/m.csv" "unknown correction method 'magic'" \
  "$bin" correct "$tracks" --model "$dir/model.json" --out "$dir/m.csv" --method magic
expect_bad "$dir/n.csv" "needs --model" "$bin" correct "$tracks" --out "$dir/n.csv"
expect_bad "$dir/w.csv" "window must be 0" \
  "$bin" correct "$tracks" --model "$dir/model.json" --out "$dir/w.csv" --window 4
expect_bad "$dir/x.json" "missing.csv" "$bin" fit "$dir/missing.csv" --out "$dir/x.json"
echo "PASS"
