#!/usr/bin/env bash
# End-to-end: startrail track on hand-written star points.
# Usage: track.sh <startrail-binary> <scratch-dir> <shared-dir>
set -u
bin="$1"
dir="$2"
rm -rf "$dir"
mkdir -p "$dir"
fail() { echo "FAIL: $*" >&2; exit 1; }

# Three stars moving linearly over 20 frames (10 Hz); star 2 is missed in frame 8.
awk 'BEGIN {
  print "frame,time_s,x,y,flux,hip";
  for (k = 0; k < 20; k++) {
    t = k * 0.1;
    printf "%d,%.1f,%.3f,%.3f,1000,1\n", k, t, 100 + 3.0 * k, 200 + 1.0 * k;
    if (k != 8) printf "%d,%.1f,%.3f,%.3f,800,2\n", k, t, 400 + 3.0 * k, 600 + 1.0 * k;
    printf "%d,%.1f,%.3f,%.3f,600,3\n", k, t, 700 + 3.0 * k, 300 + 1.0 * k;
  }
}' > "$dir/points.csv"

"$bin" track "$dir/points.csv" --out "$dir/tracks.csv" --trail "$dir/trail.png" \
  > "$dir/stdout.txt" 2> "$dir/stderr.txt" || { cat "$dir/stderr.txt"; fail "track exited non-zero"; }
[ -s "$dir/tracks.csv" ] || fail "no tracks.csv"
[ -s "$dir/trail.png" ] || fail "no trail.png"
head -c 8 "$dir/trail.png" | od -An -c | grep -q 'P   N   G' || fail "trail.png is not a PNG"
grep -q "trajectories out: *3" "$dir/stdout.txt" || { cat "$dir/stdout.txt"; fail "summary does not say 3 trajectories"; }

# Lengths per trajectory, as "hip:count" sorted, and each trajectory holds one star only.
hip_col=$(head -1 "$dir/tracks.csv" | tr ',' '\n' | grep -n '^hip$' | cut -d: -f1)
[ -n "$hip_col" ] || fail "no hip column in tracks.csv"
got=$(awk -F, -v h="$hip_col" 'NR > 1 { n[$1]++; s[$1] = s[$1] "" $h "," }
  END { for (t in n) { split(s[t], a, ","); for (i = 2; i < n[t]; i++) if (a[i] != a[1]) print "mixed"; print a[1] ":" n[t] } }' \
  "$dir/tracks.csv" | sort | tr '\n' ' ')
[ "$got" = "1:20 2:19 3:20 " ] || fail "unexpected trajectories: '$got' (want '1:20 2:19 3:20 ')"

# Frames in order within a trajectory.
awk -F, 'NR > 1 { if ($1 in last && $2 <= last[$1]) { print "bad order"; exit 1 } last[$1] = $2 }' \
  "$dir/tracks.csv" || fail "frames not increasing within a trajectory"

# Malformed CSV: non-zero exit, message with file:line, and no output file.
printf 'frame,time_s,x,y\n0,0,1,2\n1,0.1,oops,2\n' > "$dir/bad.csv"
if "$bin" track "$dir/bad.csv" --out "$dir/bad_tracks.csv" 2> "$dir/bad_stderr.txt"; then
  fail "malformed CSV accepted"
fi
grep -q "bad.csv:3" "$dir/bad_stderr.txt" || { cat "$dir/bad_stderr.txt"; fail "error does not name bad.csv:3"; }
[ ! -e "$dir/bad_tracks.csv" ] || fail "output written for malformed input"

# Time running backwards: non-zero, no output.
printf 'frame,time_s,x,y\n0,1.0,1,2\n1,0.5,2,2\n' > "$dir/back.csv"
if "$bin" track "$dir/back.csv" --out "$dir/back_tracks.csv" 2> /dev/null; then
  fail "time running backwards accepted"
fi
[ ! -e "$dir/back_tracks.csv" ] || fail "output written for backwards time"

# Empty file: non-zero. Too few points: success with a warning and an empty table.
: > "$dir/empty.csv"
if "$bin" track "$dir/empty.csv" --out "$dir/empty_tracks.csv" 2> /dev/null; then
  fail "empty file accepted"
fi
printf 'frame,time_s,x,y\n0,0,1,2\n1,0.1,2,2\n' > "$dir/few.csv"
"$bin" track "$dir/few.csv" --out "$dir/few_tracks.csv" > /dev/null 2> "$dir/few_stderr.txt" \
  || fail "too few points should not be an error"
grep -q "warning" "$dir/few_stderr.txt" || fail "no warning for too few points"
[ "$(wc -l < "$dir/few_tracks.csv")" -eq 1 ] || fail "few_tracks.csv should hold only the header"

# --images: star trail as the max over frames (tiny PGM frames written with awk).
mkdir -p "$dir/frames"
for k in 0 1 2; do
  awk -v k="$k" 'BEGIN { print "P2"; print "40 30"; print "255";
    for (y = 0; y < 30; y++) { line = ""; for (x = 0; x < 40; x++) {
      v = (x == 5 + 10 * k && y == 7) ? 250 : 10; line = line v " " } print line } }' \
    > "$dir/frames/f$k.pgm"
done
"$bin" track "$dir/points.csv" --out "$dir/tracks2.csv" --trail "$dir/stack.png" \
  --images "$dir/frames" -q || fail "track --images failed"
# PNG IHDR: width and height (big-endian) at bytes 16..23.
size=$(od -An -tu1 -j16 -N8 "$dir/stack.png" | awk '{ print $1*16777216+$2*65536+$3*256+$4 "x" $5*16777216+$6*65536+$7*256+$8 }')
[ "$size" = "40x30" ] || fail "stack.png is $size, want 40x30"
# A folder without images: non-zero, no output.
mkdir -p "$dir/noimages"
if "$bin" track "$dir/points.csv" --out "$dir/tracks3.csv" --trail "$dir/t3.png" \
  --images "$dir/noimages" 2> /dev/null; then
  fail "empty --images folder accepted"
fi
[ ! -e "$dir/tracks3.csv" ] && [ ! -e "$dir/t3.png" ] || fail "output written despite the error"
echo "PASS"
