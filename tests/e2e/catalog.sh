#!/usr/bin/env bash
# End-to-end: startrail catalog summary, query, export, CSV round trip and a missing folder.
# Usage: catalog.sh <startrail-binary> <scratch-dir> <shared-dir>
set -u
bin="$1"
dir="$2"
rm -rf "$dir"
mkdir -p "$dir"
fail() { echo "FAIL: $*" >&2; exit 1; }
stel=/usr/share/stellarium/stars/default
if [ ! -f "$stel/stars_0_0v0_8.cat" ] || [ ! -f "$stel/stars_1_0v0_8.cat" ]; then
  echo "SKIP: stellarium-data not installed (apt-get install --no-install-recommends stellarium-data)"
  exit 77
fi

# Summary: files 0+1 hold 26,785 records below V 7.5 (CATALOG.md).
"$bin" catalog --catalog-dir "$stel" > "$dir/summary.txt" 2> "$dir/stderr.txt" ||
  { cat "$dir/stderr.txt"; fail "catalog summary exited non-zero"; }
grep -Eq "records V < 7.5 +26785$" "$dir/summary.txt" || { cat "$dir/summary.txt"; fail "summary count"; }
grep -q "epoch assumption" "$dir/summary.txt" || fail "summary does not state the epoch assumption"

# Query around Vega: HIP 91262 listed, first (brightest), within 0.01 deg of the centre.
"$bin" catalog query --ra 279.2347 --dec 38.7837 --radius 2 --mag 6 --epoch 2016.5 \
  > "$dir/query.txt" 2> "$dir/stderr.txt" || { cat "$dir/stderr.txt"; fail "query exited non-zero"; }
first=$(grep -v '^#' "$dir/query.txt" | awk 'NR == 2 { print $1 }')
[ "$first" = "91262" ] || { cat "$dir/query.txt"; fail "Vega (HIP 91262) is not the first star listed"; }
sep=$(grep -v '^#' "$dir/query.txt" | awk 'NR == 2 { print $8 }')
awk -v s="$sep" 'BEGIN { exit !(s < 0.01) }' || fail "Vega listed $sep deg from its position"

# Export V < 6: 4,979 records in file 0, fewer after merging same-HIP pairs closer than 5".
"$bin" catalog --mag 6 --epoch 2016.5 > "$dir/summary6.txt" || fail "summary --mag 6"
stars=$(awk '/^stars:/ { print $2 }' "$dir/summary6.txt")
merged=$(awk '/^duplicates merged:/ { print $3 }' "$dir/summary6.txt")
spurious=$(awk '/^spurious dropped:/ { print $3 }' "$dir/summary6.txt")
[ $((stars + merged + spurious)) -eq 4979 ] || fail "stars $stars + merged $merged + spurious $spurious != 4979"
"$bin" catalog export --mag 6 --epoch 2016.5 --out "$dir/stars.csv" 2> "$dir/stderr.txt" ||
  { cat "$dir/stderr.txt"; fail "export exited non-zero"; }
# A plain CSV (one header row, no comment lines); the epoch and assumptions in stars.json.
grep -q '"epoch_jyear": 2016.5' "$dir/stars.json" || fail "the sidecar stars.json does not state the epoch"
grep -q '^#' "$dir/stars.csv" && fail "export has comment lines"
head -1 "$dir/stars.csv" | grep -q '^hip,ra_deg,dec_deg,vmag' || fail "export header"
rows=$(grep -v '^#' "$dir/stars.csv" | tail -n +2 | wc -l)
[ "$rows" -eq "$stars" ] || fail "export has $rows rows, summary says $stars stars"
[ "$rows" -gt 4800 ] && [ "$rows" -lt 4979 ] || fail "export row count $rows not in (4800, 4979)"

# Round trip: the export read back as a CSV catalog gives the same stars, Vega where it was.
"$bin" catalog --source csv --file "$dir/stars.csv" --mag 6 --epoch 2016.5 > "$dir/rt.txt" ||
  fail "reading the export back failed"
rt=$(awk '/^stars:/ { print $2 }' "$dir/rt.txt")
[ "$rt" -eq "$rows" ] || fail "round trip: $rt stars, export had $rows"
"$bin" catalog query --source csv --file "$dir/stars.csv" --ra 279.2347 --dec 38.7837 \
  --radius 2 --mag 6 --epoch 2016.5 > "$dir/query_rt.txt" || fail "query on the export"
diff <(grep -v '^#' "$dir/query.txt" | awk '{ print $1, $2, $3, $4 }') \
  <(grep -v '^#' "$dir/query_rt.txt" | awk '{ print $1, $2, $3, $4 }') > /dev/null ||
  fail "query on the exported CSV differs from the query on the Stellarium catalog"

# Error: nonexistent folder → non-zero exit, a message naming it, no output file.
if "$bin" catalog export --catalog-dir "$dir/no_such_dir" --mag 6 --out "$dir/bad.csv" \
  2> "$dir/err.txt"; then
  fail "export with a missing --catalog-dir succeeded"
fi
[ ! -e "$dir/bad.csv" ] || fail "an output file was written despite the error"
ls "$dir" | grep -q 'bad.csv' && fail "a temporary output file was left behind"
grep -q "no_such_dir" "$dir/err.txt" || fail "error does not name the folder"
grep -q "apt-get install" "$dir/err.txt" || fail "error does not give the apt-get command"
STARTRAIL_CATALOG_DIR="$dir/env_dir" "$bin" catalog 2> "$dir/err_env.txt" && fail "env override ignored"
grep -q "env_dir" "$dir/err_env.txt" || fail "STARTRAIL_CATALOG_DIR not used"
echo "catalog e2e: ok (query found Vega, export $rows rows at J2016.5)"
exit 0
