#!/usr/bin/env bash
# e2e: no data lost (issue 9, "Data loss and system damage"). Every command that writes is run
# against outputs it must refuse — device nodes, FIFOs, sockets, its own inputs, folders it did
# not make, outputs below a file — and against the cases it must handle: a symlink written
# through, `--out -` on stdout, its own earlier output folder. After each case: the exit
# status, the inputs and foreign files unchanged (checksums), no output of a failed command,
# and no `*.tmp-*` left anywhere; then SIGINT/SIGTERM/SIGKILL during long runs.
# Usage: outputs.sh <startrail> <scratch-dir> <shared-dir>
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

# Small PGM frames (three Gaussian stars on a noisy sky), as in extract.sh.
make_pgm() {
  awk -v W="$1" -v H="$2" -v seed="$3" -v dx="$4" 'BEGIN {
    srand(seed); print "P2"; print W, H; print 65535;
    n = split("15.3 40.6 52.1", sx, " "); split("12.7 30.2 10.5", sy, " ");
    for (y = 0; y < H; y++) {
      line = "";
      for (x = 0; x < W; x++) {
        v = 1000;
        for (k = 1; k <= n; k++) v += 8000 * exp(-((x - sx[k] - dx)^2 + (y - sy[k])^2) / 3.38);
        u1 = rand(); if (u1 < 1e-12) u1 = 1e-12;
        v += 10 * sqrt(-2 * log(u1)) * cos(6.283185307179586 * rand());
        line = line (x ? " " : "") int(v + 0.5);
      }
      print line;
    }
  }'
}
mkdir -p inner
for k in 0 1 2 3 4 5; do make_pgm 64 48 $((k + 1)) "$k" > "inner/f$k.pgm"; done
echo "unrelated notes" > inner/notes.txt
printf 'file,time_s\n' > times.csv
for k in 0 1 2 3 4 5; do echo "f$k.pgm,$k" >> times.csv; done
mkdir -p badframes
cp inner/f0.pgm badframes/a.pgm
head -c 300 inner/f1.pgm > badframes/b.pgm  # cut short: refused after the other frames
"$BIN" extract inner --out points.csv --frame-rate 10 --quiet 2> /dev/null || fail "making points.csv"
mkdir -p foreign && echo "precious" > foreign/keep.txt
touch afile
mkfifo fifo
python3 -c 'import socket, sys; socket.socket(socket.AF_UNIX).bind(sys.argv[1])' sock 2> /dev/null
have_device=0
mknod chardev c 1 7 2> /dev/null && have_device=1  # a copy of /dev/full's node, made here
ln -s inner/f0.pgm link_to_input.pgm
ln -s real_target.csv link.csv
ln -s inner link_to_inner
ln points.csv points_hardlink.csv

# Everything that must survive every case, with its checksum.
protected="inner/f0.pgm inner/f1.pgm inner/f5.pgm inner/notes.txt points.csv times.csv foreign/keep.txt"
sums() { md5sum $protected; }
sums > "$SCRATCH.sums"

cases=0
fails=0
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
# expect STATUS NAME [! PATH-THAT-MUST-NOT-EXIST]... -- COMMAND...
expect() {
  local want=$1 name=$2
  shift 2
  local absent=()
  while [ "$1" != "--" ]; do absent+=("$2"); shift 2; done
  shift
  cases=$((cases + 1))
  "$BIN" "$@" > "case.out" 2> "case.err"
  local got=$?
  local bad=""
  [ "$got" -eq "$want" ] || bad="exit $got, expected $want"
  for p in "${absent[@]}"; do [ -e "$p" ] && bad="$bad; '$p' exists"; done
  md5sum --quiet -c "$SCRATCH.sums" > /dev/null 2>&1 || bad="$bad; an input or foreign file changed"
  [ "$(find . -name '*.tmp-*' | head -1)" = "" ] || bad="$bad; temporaries left: $(find . -name '*.tmp-*' | head -3)"
  if [ "$want" -ne 0 ] && ! grep -q "error" case.err; then bad="$bad; no error message"; fi
  if [ -n "$bad" ]; then
    echo "FAIL [$name]: $bad"; echo "  command: $*"; sed 's/^/  stderr: /' case.err | head -5
    fails=$((fails + 1))
  fi
}
msg() {  # msg NAME TEXT: the last case's stderr holds TEXT
  grep -qF -- "$2" case.err || { echo "FAIL [$1]: message lacks '$2':"; cat case.err; fails=$((fails + 1)); }
}

# 1. Outputs that are not regular files: refused before any work, left as they are.
if [ "$have_device" = 1 ]; then
  expect 1 "extract --out device" -- extract inner/f0.pgm --out chardev
  msg "extract --out device" "is a character device"
  [ -c chardev ] || bad "the device node was replaced"
  expect 1 "track --out device" -- track points.csv --out chardev
  expect 1 "track --trail device" ! t.csv -- track points.csv --out t.csv --trail chardev
  [ -c chardev ] || bad "the device node was replaced"
fi
expect 1 "extract --out FIFO" -- extract inner/f0.pgm --out fifo
msg "extract --out FIFO" "FIFO"
[ -p fifo ] || bad "the FIFO was replaced"
if [ -S sock ]; then
  expect 1 "extract --out socket" -- extract inner/f0.pgm --out sock
  msg "extract --out socket" "socket"
  [ -S sock ] || bad "the socket was replaced"
fi
expect 1 "extract --out folder" -- extract inner/f0.pgm --out foreign
expect 1 "overlay is a file" ! p.csv -- extract inner --out p.csv --overlay afile
expect 1 "simulate --out FIFO" -- simulate --frames 1 --out fifo
expect 1 "demo --out a file" -- demo --frames 2 --out afile

# 2. A symlink as --out is written through; --out - goes to stdout.
expect 0 "symlink written through" -- extract inner/f0.pgm --out link.csv --quiet
[ -L link.csv ] && [ -s real_target.csv ] || bad "symlink replaced or its target not written"
expect 0 "--out - is stdout" ! - -- extract inner/f0.pgm --out -
head -1 case.out | grep -q '^frame,time_s,x,y' || bad "--out - did not write the CSV to stdout"
grep -q "^extract:" case.err || bad "summary of --out - should go to stderr"
expect 0 "track --out -" ! - -- track points.csv --out - --quiet
head -1 case.out | grep -q '^trajectory,frame' || bad "track --out - did not write to stdout"
expect 1 "track --trail - (PNG)" ! - -- track points.csv --out t.csv --trail -
expect 1 "symlink to an input" -- extract inner --out link_to_input.pgm

# 3. Never an input of the same command.
expect 1 "overlay = input folder" ! p.csv -- extract inner --out p.csv --overlay inner
msg "overlay = input folder" "is the input"
expect 1 "overlay = input via symlink" ! p.csv -- extract inner --out p.csv --overlay link_to_inner
expect 1 "overlay holds the input" ! p.csv -- extract inner --out p.csv --overlay . --force
expect 1 "extract --out = input" -- extract inner/f0.pgm --out inner/f0.pgm
expect 1 "extract --out = input in folder" -- extract inner --out inner/f5.pgm
expect 1 "track --out = input" -- track points.csv --out points.csv
expect 1 "track --out = hard link to input" -- track points.csv --out points_hardlink.csv
expect 1 "track --trail = input" ! t.csv -- track points.csv --out t.csv --trail points.csv
expect 1 "fit --out = input" -- fit points.csv --out points.csv
expect 1 "correct --out = input" -- correct points.csv --model points.csv --out points.csv
expect 1 "correct --rates = input" ! k.csv -- correct points.csv --method kinematic --camera points.csv --out k.csv --rates points.csv
expect 1 "attitude --out = input" -- attitude points.csv --camera points.csv --out points.csv
expect 1 "extract --out = --times" -- extract inner --out times.csv --times times.csv

# 4. A folder startrail did not make is not replaced without --force; its own is.
expect 1 "overlay foreign" ! p.csv -- extract inner --out p.csv --overlay foreign
msg "overlay foreign" "--force"
expect 1 "simulate foreign" -- simulate --frames 1 --out foreign
expect 1 "demo foreign" -- demo --frames 2 --out foreign
expect 1 "experiment foreign" -- experiment paper --seeds 1 --frames 25 --out foreign
msg "experiment foreign" "--force"
expect 0 "overlay new" -- extract inner --out p.csv --overlay ov --quiet
[ -f ov/.startrail-output ] && [ -f ov/frame_00000.png ] || bad "overlay folder not marked"
expect 0 "overlay own again" -- extract inner --out p.csv --overlay ov --quiet
mkdir -p empty
expect 0 "overlay empty folder" -- extract inner --out p.csv --overlay empty --quiet
cp -r foreign forced
expect 0 "overlay --force" -- extract inner --out p.csv --overlay forced --force --quiet
[ -e forced/keep.txt ] && bad "--force did not replace the folder"
cp -r foreign forced-exp
expect 0 "experiment --force" -- experiment paper --seeds 1 --frames 25 --min-fit-points 20 \
  --out forced-exp --force --quiet
[ -e forced-exp/keep.txt ] && bad "experiment --force did not replace the folder"
rm -f p.csv

# 5. All outputs or none; unwritable outputs noticed before the work.
expect 1 "overlay fails, --out not written" ! ../p.csv -- extract inner --out ../p.csv --overlay .
expect 1 "trail unwritable, --out not written" ! t.csv -- track points.csv --out t.csv --trail missing/t.png
expect 1 "trail in /proc, --out not written" ! t.csv -- track points.csv --out t.csv --trail /proc/startrail_e2e.png
expect 1 "out below a file" -- extract inner --out afile/p.csv
msg "out below a file" "'afile' is not a folder"
expect 1 "out in a missing folder, before any frame" -- extract inner --out missing/p.csv
grep -q "warning" case.err && bad "extract processed the frames before refusing --out"
expect 1 "same output twice" ! t.csv -- track points.csv --out t.csv --trail t.csv
expect 1 "out inside the overlay folder" ! ov2 -- extract inner --out ov2/p.csv --overlay ov2
expect 1 "work fails: bad frame" ! p.csv ! ov3 -- extract badframes --out p.csv --overlay ov3
if [ "$have_catalog" = 1 ]; then
  expect 1 "catalog export --out FIFO" -- catalog export --mag 3 --out fifo
  expect 1 "catalog export --out = --file" -- catalog export --source csv --file points.csv --out points.csv
  expect 0 "catalog export --out -" ! - -- catalog export --mag 2 --out -
  grep -q '^hip,ra_deg' case.out || bad "catalog export --out - did not write to stdout"
fi

# 6. Interrupted runs leave no temporaries; a killed run's are removed by the next run.
set -m  # background jobs in their own process group, so SIGINT reaches them
interrupt() {  # interrupt SIGNAL STAGING-GLOB COMMAND...: signal once staging exists
  local sig=$1 glob=$2
  shift 2
  cases=$((cases + 1))
  "$BIN" "$@" > /dev/null 2> int.err &
  local pid=$!
  for _ in $(seq 100); do compgen -G "$glob" > /dev/null && break; sleep 0.05; done
  sleep 0.2
  if ! kill -0 "$pid" 2> /dev/null; then
    echo "FAIL [$sig]: '$*' ended before it could be interrupted"; fails=$((fails + 1)); return
  fi
  kill "-$sig" "$pid"
  wait "$pid"
  local rc=$?
  [ "$sig" = KILL ] && return
  [ "$rc" -gt 128 ] || { echo "FAIL [$sig]: exit $rc, expected death by the signal"; fails=$((fails + 1)); }
  if [ -n "$(find . /tmp -maxdepth 1 -name "*.tmp-$pid-*" 2> /dev/null)" ]; then
    echo "FAIL [$sig]: temporaries of $pid left: $(find . -name "*.tmp-$pid-*" | head -3)"
    fails=$((fails + 1))
  fi
}
if [ "$have_catalog" = 1 ]; then
  interrupt INT 'sim.tmp-*' simulate --frames 400 --threads 1 --out sim
  [ -e sim ] && bad "interrupted simulate left its output folder"
  "$BIN" simulate --frames 30 --seed 2 --out frames30 --quiet || fail "simulate 30 frames"
  set +m
  expect 1 "simulate --out holds --config" -- simulate --config frames30/scenario.json --out frames30
  msg "simulate --out holds --config" "holds the input"
  set -m
  # 30 frames extract in ~0.2 s now: the same frames 16 times over (links), ~3 s, to be
  # interrupted mid-run however fast the machine.
  mkdir frames480
  for k in $(seq 10 25); do
    for f in frames30/*.fits; do ln "$f" "frames480/${k}_${f##*/}" 2> /dev/null || cp "$f" "frames480/${k}_${f##*/}"; done
  done
  interrupt TERM 'ovl.tmp-*' extract frames480 --frame-rate 4 --out p.csv --overlay ovl --method gauss --threads 1
  [ -e p.csv ] || [ -e ovl ] && bad "interrupted extract left an output"
  interrupt KILL 'sim.tmp-*' simulate --frames 400 --threads 1 --out sim
  compgen -G 'sim.tmp-*' > /dev/null || bad "SIGKILL left no staging folder to clean (test is void)"
  "$BIN" simulate --frames 1 --out sim --quiet || bad "simulate after a killed run"
  [ -z "$(find . -name '*.tmp-*')" ] || bad "stale temporaries of the killed run not removed"
fi
set +m

echo "outputs e2e: $cases cases, $fails failed"
[ "$fails" -eq 0 ] || exit 1
echo "outputs e2e: all checks passed"
