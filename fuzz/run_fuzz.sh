#!/usr/bin/env bash
# Runs every libFuzzer target: run_fuzz.sh BIN_DIR SEED_CORPUS [SECONDS] [RUNS].
#  - SECONDS (default 10): explore for that long per target, from the committed seeds
#    (SEED_CORPUS/<target>, read only) plus the inputs found before (BIN_DIR/../fuzz-work/<target>);
#    libFuzzer's seed is random, so each run explores further.
#  - RUNS: instead, exactly RUNS executions per target with libFuzzer seed 1, from the committed
#    seeds only: the same inputs on every machine and every run (what `./run test` does, so CI
#    passes or fails by the code, not by chance or machine speed).
# Crashing inputs are written to BIN_DIR/../fuzz-artifacts/<target>/. Prints executions and
# crashes per target; exits 1 when any target crashed (an ASan/UBSan report, an exception
# other than startrail::Error, an allocation above the RSS limit, a leak or a >10 s input).
set -uo pipefail
bin=${1:?usage: run_fuzz.sh BIN_DIR SEED_CORPUS [SECONDS] [RUNS]}
seeds=${2:?usage: run_fuzz.sh BIN_DIR SEED_CORPUS [SECONDS] [RUNS]}
seconds=${3:-10}
runs=${4:-}
work=$(dirname "$bin")/fuzz-work
artifacts=$(dirname "$bin")/fuzz-artifacts
if [ -n "$runs" ]; then
  work=$(dirname "$bin")/fuzz-work-fixed
  rm -rf "${work:?}"
  budget=(-runs="$runs" -seed=1)
else
  budget=(-max_total_time="$seconds")
fi
failed=0
printf '%-18s %12s %8s  %s\n' target executions crashes "log"
for exe in "$bin"/fuzz_*; do
  name=$(basename "$exe")
  [ "$name" = fuzz_make_corpus ] && continue
  t=${name#fuzz_}
  rm -rf "${artifacts:?}/$t"  # this run's findings only
  mkdir -p "$work/$t" "$artifacts/$t"
  log="$artifacts/$t/log.txt"
  ASAN_OPTIONS=abort_on_error=1:detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$exe" "$work/$t" "$seeds/$t" "${budget[@]}" -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$artifacts/$t/" >"$log" 2>&1
  rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  crashes=$(find "$artifacts/$t" -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
              -o -name 'oom-*' | wc -l)
  if [ "$rc" -ne 0 ]; then
    failed=1
    [ "$crashes" -eq 0 ] && crashes=1
  fi
  printf '%-18s %12s %8s  %s\n' "$t" "${runs:-?}" "$crashes" "$log"
  [ "$rc" -ne 0 ] && grep -m3 -E 'ERROR|SUMMARY|terminate|runtime error' "$log" | sed 's/^/    /'
done
exit "$failed"
