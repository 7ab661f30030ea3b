#!/usr/bin/env bash
# Whole-process timing of `startrail` (start-up included) with hyperfine: --version, extract
# of one 1024² 16-bit frame as FITS, TIFF and PGM (simulated into a scratch folder), and
# solve of ../shared/data/lost/lost_0.png at a 20° field of view with a saved database
# (`startrail database --fov-deg 20`, built first; as README.md's speed table).
#   tools/startup_timing.sh [path/to/startrail] [hyperfine options...]
# Defaults: build/startrail, `-N -w 5 -r 40`. Needs hyperfine, netpbm (pngtopnm, pnmtotiff).
# BASELINE=path/to/other/startrail also times that binary in the same run (rows "baseline").
# Quote the load (printed first) with the figures: other work on the machine shifts them.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
exe=$(realpath "${1:-$here/build/startrail}")
shift || true
opts=("$@")
((${#opts[@]})) || opts=(-N -w 5 -r 40)
scratch=$(mktemp -d /tmp/startrail-startup.XXXXXX)
trap 'rm -rf "$scratch"' EXIT
"$exe" simulate --frames 1 --png --out "$scratch/sim" --quiet
pngtopnm "$scratch/sim/frame_000000.png" > "$scratch/frame.pgm"
pnmtotiff "$scratch/frame.pgm" > "$scratch/frame.tif" 2>/dev/null
cp "$scratch/sim/frame_000000.fits" "$scratch/frame.fits"
lost="$here/../shared/data/lost/lost_0.png"
[ -f "$lost" ] && "$exe" database --fov-deg 20 --out "$scratch/db20.bin" > /dev/null
uptime
cmds=()
for bin in ${BASELINE:+"$(realpath "$BASELINE")"} "$exe"; do
  cmds+=("$bin --version")
  for f in fits tif pgm; do cmds+=("$bin extract $scratch/frame.$f --out $scratch/points_$f.csv"); done
  [ -f "$lost" ] && cmds+=("$bin solve $lost --fov-deg 20 --database $scratch/db20.bin --json")
done
hyperfine "${opts[@]}" "${cmds[@]}" --export-json "$scratch/times.json" > /dev/null
python3 - "$scratch/times.json" "$scratch/" "$exe" "$here/../shared/data/lost/" "${BASELINE:+$(realpath "$BASELINE")}" <<'PY'
import json, sys
print("| command | wall, mean ± σ (ms) | median (ms) | min (ms) | CPU user + sys (ms) |")
print("|---|---|---|---|---|")
for r in json.load(open(sys.argv[1]))["results"]:
    c = r["command"]
    for s, t in zip(sys.argv[2:], ["", "startrail", "", "baseline"]):
        if s:
            c = c.replace(s, t)
    ms = lambda x: 1000 * x
    print(f"| `{c}` | {ms(r['mean']):.1f} ± {ms(r['stddev']):.1f} | {ms(r['median']):.1f} "
          f"| {ms(r['min']):.1f} "
          f"| {ms(r['user']):.1f} + {ms(r['system']):.1f} |")
PY
uptime
