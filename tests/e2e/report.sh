#!/usr/bin/env bash
# End to end: the demo's report.html — self-contained, deterministic, each section present or
# saying what it lacks — then rendered in headless Chromium at a laptop and a phone size
# (report_browser_check.py: not blank, every plot laid out with marks, no console error, no
# network request). Skips the browser part (exit 77) when Debian's chromium is absent.
set -euo pipefail
bin=$1 scratch=$2
here=$(cd "$(dirname "$0")" && pwd)
[ -d /usr/share/stellarium/stars/default ] || { echo "SKIP: stellarium-data not installed"; exit 77; }
rm -rf "$scratch" && mkdir -p "$scratch"
"$bin" demo --out "$scratch/demo" --frames 24 --seed 2 > /dev/null
html=$scratch/demo/report.html
[ -s "$html" ] || { echo "demo wrote no report.html"; exit 1; }
# Self-contained: no script, no external URL (the SVG namespace is not fetched).
if grep -q "<script" "$html"; then echo "report has a script"; exit 1; fi
if grep -o 'https\?://[^"]*' "$html" | grep -v '^http://www.w3.org/2000/svg$' | grep -q .; then
  echo "report names an external URL"; exit 1
fi
if grep -qi "nan" <(grep -o '<svg.*</svg>' "$html"); then echo "NaN in a plot"; exit 1; fi
# Sections of the demo (which corrects with the ellipsoid model) have plots; the others name
# their missing files.
for id in star-map trajectories errors-corrected residuals; do
  grep -q "<section id=\"$id\" class=\"shown\">" "$html" || { echo "section $id not shown"; exit 1; }
done
grep -q "Not shown: missing <code>model.json</code>" "$html"
# The report command on the same folder gives the same bytes (the demo names it by --out).
"$bin" report "$scratch/demo" --out "$scratch/again.html" > "$scratch/report_stdout.txt"
cmp "$html" "$scratch/again.html"
grep -q "shown:   Star map of one frame" "$scratch/report_stdout.txt"
# Bad input: not a folder → usage error, nothing written.
if "$bin" report "$scratch/nosuch" --out "$scratch/bad.html" 2> /dev/null; then exit 1; fi
[ ! -e "$scratch/bad.html" ]
# The kinematic model beside the ellipsoid one: its rates against the truth, both corrections
# side by side (`correct --method kinematic` once it exists, `correct-kinematic` until then).
kin=(correct "$scratch/demo/tracks.csv" --method kinematic)
"$bin" correct --help | grep -q -- --rates || kin=(correct-kinematic "$scratch/demo/tracks.csv")
"$bin" "${kin[@]}" --camera "$scratch/demo/simulated/scenario.json" --quiet \
  --out "$scratch/demo/corrected_kinematic.csv" --rates "$scratch/demo/rates.csv"
"$bin" report "$scratch/demo" --quiet
for id in rate errors-kinematic methods-compared; do
  grep -q "<section id=\"$id\" class=\"shown\">" "$html" || { echo "section $id not shown"; exit 1; }
done
# As a person sees it.
python3 "$here/report_browser_check.py" "$html" --shots "$scratch/shots"
