#!/usr/bin/env bash
# The replay engine thread's cost per 1 kHz sample (issue 8), two ways:
#
#   instructions  callgrind, load-independent: the engine thread's (the `roadmu` main thread's)
#                 instructions for the first 10 s of a 4-corner log minus those for its first
#                 1 s, over the 9000 samples between (start-up, mostly the observer design's
#                 SVDs, cancels out);
#   cpu           perf sampling at 10 kHz of a replay: the engine thread's CPU time (every
#                 thread not named replay-*), median of REPS runs, per sample.
#
# Usage: bash scripts/engine_cost.sh LOG [BIN ...]
#   LOG: a candump log of 4-corner 1 kHz driving (14 frames per sample), >= 10 s;
#   BIN: roadmu binaries to compare (default: target/release/roadmu, built if missing).
#   REPS=N (default 3) for the perf runs; CPU=0 skips them (the machine is shared: noisy).
# Needs valgrind (callgrind_annotate) and perf.
set -euo pipefail
cd "$(dirname "$0")/.."
LOG=$(realpath "$1")
shift
[ $# -gt 0 ] || { [ -x target/release/roadmu ] || cargo build --release --quiet; set -- target/release/roadmu; }
REPS=${REPS:-3}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
head -n 14014 "$LOG" >"$TMP/s1.log"
head -n 140014 "$LOG" >"$TMP/s10.log"
frames=$(wc -l <"$LOG")
thread_instructions() { # BIN LOG -> the main thread's instructions
  valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file="$TMP/cg" \
    "$1" -q replay "$2" --out "$TMP/cg.csv" >/dev/null 2>&1
  callgrind_annotate "$TMP/cg-01" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}'
  rm -f "$TMP"/cg*
}
echo "| binary | instructions / sample | engine CPU / sample |"
echo "|---|---:|---:|"
for bin in "$@"; do
  a=$(thread_instructions "$bin" "$TMP/s1.log")
  b=$(thread_instructions "$bin" "$TMP/s10.log")
  cpu="-"
  if [ "${CPU:-1}" != 0 ]; then
    cpu=$(for _ in $(seq "$REPS"); do
      perf record -q -F 10000 -o "$TMP/p.data" "$bin" -q replay "$LOG" --out "$TMP/p.csv" \
        >/dev/null 2>&1
      perf script -i "$TMP/p.data" -F comm 2>/dev/null | awk '$1 !~ /^replay-/ {n++} END {print n}'
    done | sort -n | awk -v f="$frames" '{a[NR] = $1} END {
      printf "%.2f µs", a[int((NR + 1) / 2)] / 10000 / (f / 14) * 1e6 }')
  fi
  echo "| $bin | $(((b - a) / 9000)) | $cpu |"
done
