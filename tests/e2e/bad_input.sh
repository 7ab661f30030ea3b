#!/usr/bin/env bash
# e2e: the exit-status scheme (0 done, 1 bad input, 2 usage error, 3 internal) and bad values
# refused with the option name the user typed (issue 9). Table-driven: each case gives the
# expected status, a fragment the message must hold, and the command; every refused case
# must also leave no output and no temporary behind.
# Usage: bad_input.sh <startrail> <scratch-dir> <shared-dir>
set -u
BIN=$1
SCRATCH=$2
rm -rf "$SCRATCH"
mkdir -p "$SCRATCH"
cd "$SCRATCH" || exit 1
fail() { echo "FAIL: $*" >&2; exit 1; }
stel=${STARTRAIL_CATALOG_DIR:-/usr/share/stellarium/stars/default}
have_catalog=0
[ -f "$stel/stars_0_0v0_8.cat" ] && have_catalog=1

# A small frame (P2 PGM, one Gaussian star) and points of three stars over 12 frames.
awk 'BEGIN { srand(3); print "P2"; print 48, 40; print 65535;
  for (y = 0; y < 40; y++) { l = "";
    for (x = 0; x < 48; x++) { v = 1000 + 8000 * exp(-((x - 20.3)^2 + (y - 15.6)^2) / 3.4);
      v += 10 * sqrt(-2 * log(rand() + 1e-12)) * cos(6.2831853 * rand());
      l = l (x ? " " : "") int(v + 0.5) }
    print l } }' > a.pgm
cp a.pgm b.pgm
awk 'BEGIN { print "frame,time_s,x,y,flux";
  for (k = 0; k < 12; k++) for (s = 0; s < 3; s++)
    printf "%d,%.1f,%.3f,%.3f,1000\n", k, k * 0.1, 100 + 200 * s + 3 * k, 200 + 50 * s + k }' > points.csv

cases=0
fails=0
# expect STATUS FRAGMENT COMMAND...   (FRAGMENT "" = any message)
expect() {
  local want=$1 fragment=$2
  shift 2
  cases=$((cases + 1))
  timeout 20 "$BIN" "$@" > case.out 2> case.err
  local got=$? bad=""
  [ "$got" -eq "$want" ] || bad="exit $got, expected $want"
  if [ -n "$fragment" ] && ! grep -qF -- "$fragment" case.err; then bad="$bad; message lacks '$fragment'"; fi
  if [ "$want" -ne 0 ]; then
    [ -e out.csv ] || [ -e outdir ] || [ -e trail.png ] && bad="$bad; an output was written"
    grep -Eq '[0-9]{20}' case.err && bad="$bad; unreadable number in the message"
  fi
  [ -z "$(find . -name '*.tmp-*' | head -1)" ] || bad="$bad; temporaries left"
  if [ -n "$bad" ]; then
    echo "FAIL: $bad"; echo "  command: $*"; sed 's/^/  stderr: /' case.err | head -4
    fails=$((fails + 1))
  fi
  rm -rf out.csv outdir trail.png
}

# --- Exit status: usage errors are 2, with a helpful message -----------------------------
expect 2 "a command is required" 
expect 2 "did you mean 'extract'" extrat a.pgm --out out.csv
expect 2 "did you mean 'points'" evaluate pints x.csv --truth x.csv
expect 2 "needs a command: points, tracks" evaluate
expect 2 "did you mean 'query'" catalog qurey --ra 1 --dec 2
expect 2 "not expected: --bogus" extract a.pgm --out out.csv --bogus
expect 2 "--out is required" extract a.pgm
expect 2 "inputs is required" extract --out out.csv
expect 2 "--sigma" extract a.pgm --out out.csv --sigma abc
expect 0 "" --help
expect 0 "" extract --help
expect 0 "" --version
"$BIN" track --help | grep -q "Exit status: 0 done; 1 bad input" || { echo "FAIL: no exit-status footer"; fails=$((fails + 1)); }
# --- Exit status: bad input files are 1 ---------------------------------------------------
expect 1 "does not exist" extract nosuch.pgm --out out.csv
printf 'frame,time_s,x\n0,0,1\n' > short.csv
expect 1 "short.csv" track short.csv --out out.csv
expect 0 "" extract a.pgm --out out2.csv --quiet

# --- Values accepted without a word (issue 9): refused with the typed name and the unit -----
for v in nan -5 inf; do expect 2 "--gain" extract a.pgm --out out.csv --gain "$v"; done
for v in -2 nan 1e6; do expect 2 "--psf-sigma" extract a.pgm --out out.csv --psf-sigma "$v"; done
for v in nan -1 0; do expect 2 "--saturation" extract a.pgm --out out.csv --saturation "$v"; done
expect 2 "--sigma: must be > 0 and ≤ 1000, got -1" extract a.pgm --out out.csv --sigma -1
expect 2 "--filter-sigma" extract a.pgm --out out.csv --filter-sigma nan
expect 2 "--frame-rate" extract a.pgm --out out.csv --frame-rate -3
expect 2 "--min-pixels" extract a.pgm --out out.csv --min-pixels 0
expect 2 "--tile" extract a.pgm --out out.csv --tile 1
expect 2 "--threads" extract a.pgm --out out.csv --threads -1
printf 'file,time_s\na.pgm,2\nb.pgm,1\n' > dec_times.csv
expect 1 "frame 1 ('b.pgm') at 1 s is not after frame 0 ('a.pgm') at 2 s" extract a.pgm b.pgm --out out.csv --times dec_times.csv
printf 'file,time_s\na.pgm,2\nb.pgm,2\n' > eq_times.csv
expect 1 "is not after" extract a.pgm b.pgm --out out.csv --times eq_times.csv
expect 2 "--width: must be between 0 and 1e+06 px, got -5 px" evaluate points points.csv --truth points.csv --width -5
expect 2 "--min-length" evaluate tracks points.csv --truth points.csv --min-length -3
expect 2 "--radius" evaluate points points.csv --truth points.csv --radius nan
expect 2 "--radius" evaluate points points.csv --truth points.csv --radius 0
expect 1 "no such file" evaluate points nosuch.csv --truth points.csv
expect 1 "is a folder" track . --out out.csv
expect 2 "--width" track points.csv --out out.csv --trail trail.png --width 65536 --height 65536
expect 2 "limited to 64 Mpx" track points.csv --out out.csv --trail trail.png --width 16384 --height 16384
expect 2 "--height" track points.csv --out out.csv --trail trail.png --height -1
for o in --gate --gate-sigmas --gate-growth --new-gate --max-gate --noise --max-step; do
  expect 2 "$o" track points.csv --out out.csv "$o" nan
done
expect 2 "--gate" track points.csv --out out.csv --gate 0
for o in --min-length --window --confirm --max-coast --tentative-coast; do
  expect 2 "$o" track points.csv --out out.csv "$o" -3
done
# Duplicate rows: an error naming both lines, never a silent double count.
{ cat points.csv; tail -n +2 points.csv; } > dup_points.csv
expect 1 "dup_points.csv:38: the star point of frame 0 at x = 100, y = 200 repeats line 2" track dup_points.csv --out out.csv
expect 1 "repeats line" evaluate points dup_points.csv --truth points.csv
awk 'BEGIN { print "frame,hip,vmag,x_mid,y_mid,x_avg,y_avg,photons";
  print "0,7,5,10,10,10,10,100"; print "0,8,5,30,30,30,30,100"; print "0,7,5,10,10,10,10,100" }' > dup_truth.csv
expect 1 "dup_truth.csv:4: frame 0, hip 7 at the same position repeats line 2" evaluate points points.csv --truth dup_truth.csv
printf 'hip,ra_deg,dec_deg,vmag\n24608,79.17,45.99,0.08\n24608,79.17,45.99,0.08\n' > dup_cat.csv
expect 1 "repeats line 2" catalog --source csv --file dup_cat.csv
printf 'hip,ra_deg,dec_deg,vmag,epoch\n24608,79.17,45.99,0.08,1e9\n' > epoch_cat.csv
expect 1 "column 'epoch': 1e+09 is not a Julian year" catalog --source csv --file epoch_cat.csv
# What spreadsheets write is read: a byte order mark, quoted names and fields, CRLF.
awk 'BEGIN { printf "\xef\xbb\xbf\"frame\",\"time_s\",\"x\",\"y\",\"flux\"\r\n" }
  NR > 1 { split($0, f, ","); printf "%s,\"%s\",%s,%s,%s\r\n", f[1], f[2], f[3], f[4], f[5] }' points.csv > sheet.csv
expect 0 "" track sheet.csv --out out2.csv --quiet
[ "$(tail -n +2 out2.csv | wc -l)" -eq 36 ] || { echo "FAIL: spreadsheet CSV: expected 36 tracked points"; fails=$((fails + 1)); }
printf 'frame,time_s,x,y\n0,"0,1,2\n' > badquote.csv
expect 1 "badquote.csv:2: a quoted field is not closed" track badquote.csv --out out.csv
# Catalog options before the subcommand are used, not silently ignored.
printf 'hip,ra_deg,dec_deg,vmag\n24608,79.17,45.99,0.08\n32349,101.29,-16.72,-1.46\n' > cat.csv
expect 0 "" catalog --source csv --file cat.csv query --ra 79.17 --dec 45.99 --radius 1
grep -q "^ *24608 " case.out || { echo "FAIL: catalog --source before query ignored"; fails=$((fails + 1)); }
expect 1 "does not exist" catalog --catalog-dir /nonexistent query --ra 1 --dec 2
expect 2 "--epoch" catalog --epoch 1e9 query --ra 1 --dec 2
expect 0 "" catalog --source csv --file cat.csv --epoch 2100 export --out -
grep -q ",2100$" case.out || { echo "FAIL: catalog --epoch before export ignored"; fails=$((fails + 1)); }
expect 2 "--radius" catalog query --ra 1 --dec 2 --radius nan
expect 2 "--dec" catalog query --ra 1 --dec 91
expect 2 "--ra" catalog query --ra nan --dec 1
expect 2 "--mag" catalog query --ra 1 --dec 1 --mag nan
expect 2 "--merge-radius" catalog query --ra 1 --dec 1 --merge-radius -1
expect 2 "--frames" demo --frames 1 --out outdir
# simulate: physical ranges checked before any allocation, so refused at once.
expect 2 "--start: time '2016-02-30T00:00:00Z': 2016-02 has 29 days, not 30" simulate --start 2016-02-30T00:00:00Z --out outdir
expect 2 "--start" simulate --start 2015-02-29T00:00:00Z --out outdir
expect 2 "--line-time" simulate --line-time 10 --out outdir
expect 2 "--slew-rate" simulate --slew-rate 1e6 --out outdir
expect 2 "--psf-sigma" simulate --psf-sigma 10000 --out outdir
expect 2 "--snr-db: must be between -20 and 80 dB, got -100 dB" simulate --snr-db -100 --out outdir
expect 2 "--exposure" simulate --exposure nan --out outdir
expect 2 "--frame-rate" simulate --frame-rate 0 --out outdir
expect 2 "--frames" simulate --frames 0 --out outdir
expect 2 "--mag-limit" simulate --mag-limit inf --out outdir
expect 2 "--centroid-sigma" simulate --centroid-sigma -1 --points-only --out outdir
expect 2 "--slew-axis" simulate --slew-axis nan 0 1 --slew-rate 1 --out outdir
"$BIN" simulate --print-config --frames 1 > scenario.json || fail "--print-config"
edit() {  # edit NAME PYTHON-EXPR: scenario.json changed by the expression on c
  python3 -c "import json,sys; c=json.load(open('scenario.json')); $2; json.dump(c, open('$1', 'w'))"
}
edit w1e8.json "c['camera']['width'] = 100000000"
expect 1 "camera.width x camera.height = 100000000 x 1024 px: expected at most 8192" simulate --config w1e8.json --out outdir
edit w60k.json "c['camera']['width'] = 60000; c['camera']['height'] = 60000"
expect 1 "at most 8192 px per side" simulate --config w60k.json --out outdir
edit psf.json "c['imaging']['psf_sigma_px'] = 1e6"
expect 1 "imaging.psf_sigma_px: expected 0.1 to 20 px" simulate --config psf.json --out outdir
edit snr.json "c['noise']['snr_db'] = -100"
expect 1 "noise.snr_db" simulate --config snr.json --out outdir
edit epoch.json "c['orbit']['epoch_utc'] = '2016-02-30T00:00:00Z'"
expect 1 "orbit.epoch_utc" simulate --config epoch.json --out outdir
edit epoch2.json "c['orbit']['epoch_utc'] = '2016-06-01T00:00:00Z'"
expect 1 "differ by" simulate --config epoch2.json --out outdir
edit line.json "c['imaging']['line_time_s'] = 0.01"
expect 1 "imaging.line_time_s" simulate --config line.json --out outdir
# A number beyond double (found by fuzzing): nlohmann's out_of_range, reported as bad JSON.
sed 's/"focal_length_mm": [0-9.]*/"focal_length_mm": 2.3e23650898/' scenario.json > huge.json
expect 1 "huge.json: not valid JSON" simulate --config huge.json --out outdir
if [ "$have_catalog" = 1 ]; then
  expect 0 "" simulate --config scenario.json --points-only --out outdir2 --quiet
fi

echo "bad_input e2e: $cases cases, $fails failed"
[ "$fails" -eq 0 ] || exit 1
echo "bad_input e2e: all checks passed"
