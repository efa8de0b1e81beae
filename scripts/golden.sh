#!/usr/bin/env bash
# golden.sh BIN OUTDIR: simulate every shipped scenario (12 s, with and without noise), replay each
# log, and write truth.csv, bus.log, est.csv, bus_out.log, segments.csv per scenario, with
# OUTDIR.sha256 listing their hashes: compare two binaries with `diff A.sha256 B.sha256`.
set -euo pipefail
BIN=$1; OUT=$2; REPO=${REPO:-$(cd "$(dirname "$0")/.." && pwd)}
mkdir -p "$OUT"
for sc in "$REPO"/config/scenarios/*.toml; do
  n=$(basename "$sc" .toml)
  for noise in "" "--noise"; do
    d="$OUT/$n${noise:+-noise}"; mkdir -p "$d"
    "$BIN" -q simulate --scenario "$sc" --out "$d" $noise --duration 12 >/dev/null 2>&1
    "$BIN" -q replay "$d/bus.log" --out "$d/est.csv" --bus-out "$d/bus_out.log" --roughness "$d/segments.csv" > "$d/replay.txt" 2>&1 || echo "replay failed $n" >> "$d/replay.txt"
    "$BIN" -q score "$d/est.csv" "$d/truth.csv" > "$d/score.txt" 2>&1 || true
  done
done
(cd "$OUT" && find . -type f ! -name '*.txt' | sort | xargs sha256sum) > "$OUT.sha256"
echo "done $OUT"
