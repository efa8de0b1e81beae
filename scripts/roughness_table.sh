#!/usr/bin/env bash
# The roughness table (issue 9): for each scenario and corner, the IRI the daemon reports from
# its estimated profile ζ̂ against the IRI of the true profile ζ over the same road segments,
# and the ISO 8608 class from each. Every scenario goes the way a user's data would:
#
#   roadmu simulate --noise  ->  bus.log + truth.csv
#   roadmu replay bus.log --roughness segments.csv      (the daemon's segments, as on the bus)
#   roadmu score est.csv truth.csv --roughness segments.csv
#
# Usage: bash scripts/roughness_table.sh [scenario.toml ...]
#   default: the paper's two scenarios and the ISO class A-E roads.
#   ROADMU=path/to/roadmu to use another binary (default: target/release/roadmu, built if missing).
# Prints a Markdown table; "worst" is the largest |error| of a single 100 m segment.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${ROADMU:-target/release/roadmu}
[ -x "$BIN" ] || cargo build --release --quiet
if [ $# -eq 0 ]; then
  set -- config/scenarios/scenario1_throttle.toml config/scenarios/scenario2_speed_dry_to_snow.toml \
    config/scenarios/motorway_class_a.toml config/scenarios/road_class_b.toml \
    config/scenarios/road_class_c.toml config/scenarios/road_class_d.toml \
    config/scenarios/rough_class_e.toml
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| scenario | corner | valid segments | IRI from ζ̂, m/km | IRI from ζ, m/km | error % | worst segment % | class ζ̂ / ζ (equal) |"
echo "|---|---|---|---|---|---|---|---|"
for sc in "$@"; do
  name=$(basename "$sc" .toml)
  d="$work/$name"
  "$BIN" simulate --scenario "$sc" --out "$d" --noise >/dev/null 2>&1
  "$BIN" replay "$d/bus.log" --out "$d/est.csv" --roughness "$d/segments.csv" >/dev/null 2>&1
  "$BIN" score "$d/est.csv" "$d/truth.csv" --roughness "$d/segments.csv" 2>/dev/null |
    awk -v sc="$name" '
      # "  FL  3  300.9  100.0  17.135  16.998  +0.8  D/D": one valid segment.
      /^  (FL|FR|RL|RR) / { e = $7 < 0 ? -$7 : $7; if (e > worst[$1]) worst[$1] = e }
      /^roughness corner / {
        c = $3; sub(":", "", c)
        match($0, /IRI [0-9.]+ vs [0-9.]+/); split(substr($0, RSTART, RLENGTH), v, " ")
        match($0, /\(([-+0-9.]+) %\)/); pct = substr($0, RSTART + 1, RLENGTH - 4)
        match($0, /class [A-H-]\/[A-H-] \(equal in [0-9]+ of [0-9]+\)/); cls = substr($0, RSTART + 6, RLENGTH - 6)
        printf "| %s | %s | %s | %s | %s | %s | %.1f | %s |\n", sc, c, $4, v[2], v[4], pct, worst[c], cls
      }
      /^roughness: no valid segment/ { printf "| %s | - | 0 | - | - | - | - | %s |\n", sc, $0 }'
done
