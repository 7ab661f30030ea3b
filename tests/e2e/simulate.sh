#!/usr/bin/env bash
# End-to-end: startrail simulate — a 3-frame paper data set (files, FITS header cards, CSV
# headers, truth consistency), determinism (same seed → identical bytes), --config round
# trip, --points-only, and failures (bad preset, unwritable output) leaving no output.
# Usage: simulate.sh <startrail-binary> <scratch-dir> <shared-dir>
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

run() { "$bin" simulate "$@" > "$dir/stdout.txt" 2> "$dir/stderr.txt"; }

# 1. The paper preset, 3 frames.
run --preset paper --frames 3 --seed 7 --png --out "$dir/a" ||
  { cat "$dir/stderr.txt"; fail "simulate exited non-zero"; }
for f in frame_000000.fits frame_000001.fits frame_000002.fits frame_000000.png \
         truth_frames.csv truth_stars.csv scenario.json; do
  [ -s "$dir/a/$f" ] || fail "missing or empty $f"
done
[ ! -e "$dir/a/frame_000003.fits" ] || fail "more frames than asked for"
grep -q "stars per frame" "$dir/stdout.txt" || { cat "$dir/stdout.txt"; fail "no summary"; }
grep -q "smear" "$dir/stdout.txt" || fail "summary lacks the smear length"
# 16-bit FITS: 1024 x 1024 x 2 bytes of data plus header, in 2880-byte blocks.
size=$(stat -c %s "$dir/a/frame_000000.fits")
[ "$size" -ge 2097152 ] && [ $((size % 2880)) -eq 0 ] || fail "FITS size $size"
head -c 28800 "$dir/a/frame_000000.fits" | fold -w 80 > "$dir/header.txt"
for card in "BITPIX  =                   16" "NAXIS1  =                 1024" TIME_S DATE-OBS EXPTIME Q0 Q1 Q2 Q3; do
  grep -q "^$card" "$dir/header.txt" || { cat "$dir/header.txt" | head -40; fail "FITS header lacks $card"; }
done
grep -q "^DATE-OBS= '2016-06-22T10:00:01" <(head -c 28800 "$dir/a/frame_000001.fits" | fold -w 80) ||
  fail "frame 1 DATE-OBS is not start + 1 s"
# Plain CSVs (one header row, no comment lines); what the columns are is in the sidecars.
for f in truth_frames truth_stars; do
  grep -q '^#' "$dir/a/$f.csv" && fail "$f.csv has comment lines"
  grep -q '"format": "startrail.csv-metadata"' "$dir/a/$f.json" || fail "no sidecar $f.json"
done
hf=$(grep -v '^#' "$dir/a/truth_frames.csv" | head -1)
for col in frame time_s date_utc q0 q1 q2 q3 wx wy wz; do
  echo "$hf" | tr ',' '\n' | grep -qx "$col" || fail "truth_frames.csv lacks column $col: $hf"
done
hs=$(grep -v '^#' "$dir/a/truth_stars.csv" | head -1)
for col in frame hip vmag x_mid y_mid x_avg y_avg photons; do
  echo "$hs" | tr ',' '\n' | grep -qx "$col" || fail "truth_stars.csv lacks column $col: $hs"
done
[ "$(grep -v '^#' "$dir/a/truth_frames.csv" | wc -l)" -eq 4 ] || fail "truth_frames.csv rows"
# Every star lies inside the image, and the quaternions are unit.
grep -v '^#' "$dir/a/truth_stars.csv" | awk -F, 'NR > 1 { n++; if ($6 < -0.5 || $6 > 1023.5 || $7 < -0.5 || $7 > 1023.5) bad++ }
  END { exit !(n >= 9 && bad == 0) }' || fail "star truth outside the image or too few stars"
grep -v '^#' "$dir/a/truth_frames.csv" | awk -F, 'NR > 1 { n = $4*$4 + $5*$5 + $6*$6 + $7*$7; if (n < 0.999999 || n > 1.000001) bad++ }
  END { exit bad > 0 }' || fail "non-unit quaternion"
grep -q '"format": "startrail.scenario"' "$dir/a/scenario.json" || fail "scenario.json format"
grep -q '"seed": 7' "$dir/a/scenario.json" || fail "scenario.json lacks the seed"

# 2. Same seed → identical bytes, via --config of the first run; another seed differs.
run --config "$dir/a/scenario.json" --out "$dir/b" || { cat "$dir/stderr.txt"; fail "--config run"; }
for f in frame_000000.fits frame_000002.fits truth_stars.csv truth_frames.csv; do
  cmp -s "$dir/a/$f" "$dir/b/$f" || fail "$f differs between two runs with the same seed"
done
run --preset paper --frames 1 --seed 8 --out "$dir/c" || fail "seed 8 run"
cmp -s "$dir/a/frame_000000.fits" "$dir/c/frame_000000.fits" && fail "different seeds gave identical frames"
cmp -s "$dir/a/truth_stars.csv" "$dir/c/truth_stars.csv" && true  # geometry may agree

# 3. Points only: no frames, star points in the core format.
run --preset paper-0712 --frames 5 --points-only --out "$dir/p" || { cat "$dir/stderr.txt"; fail "--points-only"; }
ls "$dir/p"/*.fits > /dev/null 2>&1 && fail "--points-only wrote frames"
for f in points.csv points_true.csv truth_stars.csv; do [ -s "$dir/p/$f" ] || fail "missing $f"; done
head -1 "$dir/p/points.csv" | grep -q "^frame,time_s,x,y" || fail "points.csv header: $(head -1 "$dir/p/points.csv")"

# 4. Overrides land in the configuration.
run --preset paper --frames 2 --exposure 0.25 --frame-rate 2 --snr-db 10 --mag-limit 5 \
  --slew-rate 0.5 --print-config || fail "--print-config"
grep -q '"exposure_s": 0.25' "$dir/stdout.txt" || fail "--exposure not applied"
grep -q '"snr_db": 10' "$dir/stdout.txt" || fail "--snr-db not applied"
grep -q '"mag_limit": 5' "$dir/stdout.txt" || fail "--mag-limit not applied"

# 5. Failures: non-zero exit, a message, and no output folder.
run --preset nosuch --frames 1 --out "$dir/bad" && fail "unknown preset accepted"
grep -q "paper-0702" "$dir/stderr.txt" || { cat "$dir/stderr.txt"; fail "unknown preset: valid presets not listed"; }
[ ! -e "$dir/bad" ] || fail "output folder created for a bad preset"
run --preset paper --frames 1 --exposure 0 --out "$dir/bad" && fail "zero exposure accepted"
[ ! -e "$dir/bad" ] || fail "output folder created for a bad exposure"
touch "$dir/file"
run --preset paper --frames 1 --out "$dir/file/sub" && fail "output below a file accepted"
run --preset paper --frames 1 --out /proc/startrail_e2e_unwritable && fail "unwritable /proc output accepted"
mkdir -p "$dir/ro"
chmod a-w "$dir/ro"
if [ "$(id -u)" != 0 ]; then
  run --preset paper --frames 1 --out "$dir/ro/x" && fail "unwritable output accepted"
  [ ! -e "$dir/ro/x" ] || fail "partial output in an unwritable folder"
fi
chmod u+w "$dir/ro"
ls "$dir" | grep -q -v -E '^(a|b|c|p|ro|file|stdout.txt|stderr.txt|header.txt)$' &&
  { ls -la "$dir"; fail "temporary files left behind"; }
echo "PASS"
