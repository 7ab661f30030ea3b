#!/usr/bin/env bash
# e2e: `startrail extract` on tiny synthetic PGM frames made here with awk (three Gaussian
# blobs of known position on a noisy sky), plus bad-input cases.
# Usage: extract.sh <startrail> <scratch-dir> <shared-dir>
set -u
BIN=$1
SCRATCH=$2
rm -rf "$SCRATCH"
mkdir -p "$SCRATCH/frames"
cd "$SCRATCH" || exit 1
fail() { echo "FAIL: $*" >&2; exit 1; }

# make_pgm WIDTH HEIGHT SEED DX > file : P2, maxval 65535, sky 1000 ADU with noise σ ≈ 10,
# stars (pixel-sampled Gaussians, σ = 1.3 px, peak 8000) at (15.3+DX, 12.7), (40.6+DX, 30.2),
# (52.1+DX, 10.5).
make_pgm() {
  awk -v W="$1" -v H="$2" -v seed="$3" -v dx="$4" 'BEGIN {
    srand(seed); print "P2"; print W, H; print 65535;
    n = split("15.3 40.6 52.1", sx, " "); split("12.7 30.2 10.5", sy, " ");
    s2 = 2 * 1.3 * 1.3;
    for (y = 0; y < H; y++) {
      line = "";
      for (x = 0; x < W; x++) {
        v = 1000;
        for (k = 1; k <= n; k++) {
          ddx = x - (sx[k] + dx); ddy = y - sy[k];
          v += 8000 * exp(-(ddx * ddx + ddy * ddy) / s2);
        }
        # Box-Muller noise, sigma 10
        u1 = rand(); if (u1 < 1e-12) u1 = 1e-12; u2 = rand();
        v += 10 * sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2);
        line = line (x ? " " : "") int(v + 0.5);
      }
      print line;
    }
  }'
}

make_pgm 64 48 1 0 > frames/a.pgm
make_pgm 64 48 2 0.5 > frames/b.pgm

# 1. One file: three points at the truth.
"$BIN" extract frames/a.pgm --out one.csv || fail "extract of one frame failed"
[ -f one.csv ] || fail "no output"
rows=$(($(wc -l < one.csv) - 1))
[ "$rows" -eq 3 ] || { cat one.csv; fail "expected 3 points, got $rows"; }
check_positions() {  # file dx frame
  awk -F, -v dx="$2" -v fr="$3" 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    $c["frame"] == fr {
      split("15.3 40.6 52.1", sx, " "); split("12.7 30.2 10.5", sy, " ");
      best = 1e9;
      for (k = 1; k <= 3; k++) {
        d = sqrt(($c["x"] - sx[k] - dx)^2 + ($c["y"] - sy[k])^2); if (d < best) best = d;
      }
      if (best > 0.15) { print "point " $c["x"] "," $c["y"] " is " best " px from the truth"; bad = 1 }
      n++
    }
    END { if (n != 3) { print "frame " fr ": " n " points"; bad = 1 } exit bad }' "$1"
}
check_positions one.csv 0 0 || fail "positions (cog)"

# 2. A folder (sorted by name), Gaussian fit, frame rate, overlay.
"$BIN" extract frames --out dir.csv --method gauss --frame-rate 10 --overlay ov --threads 2 \
  || fail "extract of a folder failed"
check_positions dir.csv 0 0 || fail "positions frame 0 (gauss)"
check_positions dir.csv 0.5 1 || fail "positions frame 1 (gauss)"
awk -F, 'NR > 1 && $1 == 1 && $2 != 0.1 { bad = 1 } END { exit bad }' dir.csv \
  || fail "frame 1 time_s should be 0.1 at 10 Hz"
[ -f ov/frame_00000.png ] && [ -f ov/frame_00001.png ] || fail "overlay PNGs missing"

# 3. Times from a CSV; frame index fallback warns.
printf 'file,time_s\na.pgm,5.5\nb.pgm,6.5\n' > times.csv
"$BIN" extract frames --out t.csv --times times.csv --quiet || fail "--times"
awk -F, 'NR > 1 && !(($1 == 0 && $2 == 5.5) || ($1 == 1 && $2 == 6.5)) { bad = 1 } END { exit bad }' t.csv \
  || fail "times from CSV not used"
"$BIN" extract frames/b.pgm --out idx.csv --quiet 2> idx.err || fail "index times"
grep -q "frame index" idx.err || fail "no warning about frame-index times"

# 3b. Time order (one rule, image/frame_times.h): --times CSV, then --frame-rate, then the
# file's TIME_S card, then the frame index. FITS copies of the frames with TIME_S = 100, 101.
mkdir -p fits
python3 - frames/a.pgm fits/a.fits 100 frames/b.pgm fits/b.fits 101 <<'PY' || fail "making FITS frames"
import struct, sys
a = sys.argv[1:]
for src, dst, t in zip(a[0::3], a[1::3], a[2::3]):
    tok = open(src).read().split()
    w, h = int(tok[1]), int(tok[2])
    rows = [[int(v) for v in tok[4 + y * w:4 + (y + 1) * w]] for y in range(h)]
    pix = [v for row in reversed(rows) for v in row]  # FITS row 1 = the bottom row
    cards = [("SIMPLE", "T"), ("BITPIX", "16"), ("NAXIS", "2"), ("NAXIS1", str(w)),
             ("NAXIS2", str(h)), ("BZERO", "32768"), ("BSCALE", "1"), ("TIME_S", t + ".0")]
    hdr = "".join(f"{k:<8}= {v:>20}".ljust(80) for k, v in cards) + "END".ljust(80)
    hdr = hdr.ljust((len(hdr) + 2879) // 2880 * 2880)
    data = struct.pack(">%dh" % len(pix), *[v - 32768 for v in pix])
    data += b"\0" * ((-len(data)) % 2880)
    open(dst, "wb").write(hdr.encode() + data)
PY
"$BIN" extract fits --out hdr.csv --quiet 2> hdr.err || { cat hdr.err; fail "FITS frames"; }
check_positions hdr.csv 0 0 || fail "positions from FITS"
awk -F, 'NR > 1 && !(($1 == 0 && $2 == 100) || ($1 == 1 && $2 == 101)) { bad = 1 } END { exit bad }' hdr.csv \
  || { cat hdr.csv; fail "TIME_S header times not used"; }
! grep -q "frame index" hdr.err || fail "index warning despite TIME_S cards"
printf 'file,time_s\na.fits,5.5\nb.fits,6.5\n' > fits_times.csv
"$BIN" extract fits --out csvwins.csv --times fits_times.csv --frame-rate 10 --quiet \
  || fail "--times with FITS"
awk -F, 'NR > 1 && !(($1 == 0 && $2 == 5.5) || ($1 == 1 && $2 == 6.5)) { bad = 1 } END { exit bad }' csvwins.csv \
  || { cat csvwins.csv; fail "the --times CSV must win over TIME_S and --frame-rate"; }
"$BIN" extract fits --out ratewins.csv --frame-rate 4 --quiet || fail "--frame-rate with FITS"
awk -F, 'NR > 1 && !(($1 == 0 && $2 == 0) || ($1 == 1 && $2 == 0.25)) { bad = 1 } END { exit bad }' ratewins.csv \
  || { cat ratewins.csv; fail "--frame-rate must win over TIME_S"; }
printf 'file,time_s\na.fits,5.5\n' > partial.csv
if "$BIN" extract fits --out partial.out.csv --times partial.csv 2> partial.err; then
  fail "a frame missing from --times accepted"
fi
grep -q "b.fits" partial.err || { cat partial.err; fail "message does not name the unlisted frame"; }

# 3c. Detection filter: both work, an unknown one is refused.
"$BIN" extract frames/a.pgm --out none.csv --filter none --quiet || fail "--filter none"
check_positions none.csv 0 0 || fail "positions (--filter none)"
if "$BIN" extract frames/a.pgm --out f.csv --filter fancy 2> f.err; then fail "unknown filter accepted"; fi
grep -q "none|psf" f.err || fail "unknown filter message does not list the choices"

# 4. Nonexistent input: non-zero exit, no output.
if "$BIN" extract does_not_exist.pgm --out nope.csv 2> nope.err; then fail "nonexistent input accepted"; fi
[ ! -e nope.csv ] || fail "output written for a nonexistent input"
grep -q "does_not_exist" nope.err || fail "message does not name the input"

# 5. A corrupt file aborts (naming it) unless --skip-bad.
mkdir -p bad && cp frames/a.pgm bad/a.pgm && head -c 100 frames/b.pgm > bad/b.pgm
if "$BIN" extract bad --out bad.csv 2> bad.err; then fail "truncated file accepted"; fi
[ ! -e bad.csv ] || fail "output written despite a bad file"
grep -q "b.pgm" bad.err || { cat bad.err; fail "message does not name the bad file"; }
"$BIN" extract bad --out skip.csv --skip-bad 2> skip.err || fail "--skip-bad failed"
grep -q "skipping" skip.err || fail "--skip-bad did not warn"
[ $(($(wc -l < skip.csv) - 1)) -eq 3 ] || fail "--skip-bad: expected the good frame's 3 points"

# 6. Frames of different sizes: error.
mkdir -p sizes && cp frames/a.pgm sizes/a.pgm && make_pgm 60 48 3 0 > sizes/b.pgm
if "$BIN" extract sizes --out sizes.csv 2> sizes.err; then fail "different sizes accepted"; fi
grep -q "same size" sizes.err || fail "no size message"

# 7. Unknown method.
if "$BIN" extract frames --out m.csv --method fancy 2> /dev/null; then fail "unknown method accepted"; fi
echo "extract e2e: all checks passed"
