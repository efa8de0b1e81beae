#!/usr/bin/env bash
# Short fuzz run (CI): each cargo-fuzz target (codec, log readers, gateway, config) for 15 s, about
# 150 s in total once built.
#
#     bash tests/fuzz-short.sh            # 10 targets x 15 s
#     FUZZ_SECONDS=5 bash tests/fuzz-short.sh
#
# cargo-fuzz needs nightly compiler features; RUSTC_BOOTSTRAP=1 enables them on the stable
# toolchain. If cargo-fuzz is missing it is installed once (cargo install cargo-fuzz --locked;
# several minutes on 2 cores). Exit status: non-zero if any target found a crash (its input is
# left in fuzz/artifacts/<target>/).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
export RUSTC_BOOTSTRAP=1
secs=${FUZZ_SECONDS:-15}
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz-short: installing cargo-fuzz"
  cargo install cargo-fuzz --locked
fi
cargo fuzz build -O
for target in dbc_text frame_decode candump_line gateway_frames config_toml log_asc log_blf log_trc log_mf4 log_detect; do
  mkdir -p "corpus/$target"
  seeds=()
  opts=()
  # DBC text: seed with the project DBC; keep inputs small so that a short run tries many.
  [ "$target" = dbc_text ] && seeds=(../dbc) && opts=(-max_len=8192)
  # Config text: seed with the shipped configs (their keys are what mutations should reach).
  [ "$target" = config_toml ] && seeds=(../config) && opts=(-max_len=16384)
  echo "fuzz-short: $target for ${secs} s"
  log=$(mktemp)
  rc=0
  cargo fuzz run -O "$target" "corpus/$target" "${seeds[@]}" -- \
    -max_total_time="$secs" -print_final_stats=1 "${opts[@]}" >"$log" 2>&1 || rc=$?
  grep -E "stat::number_of_executed_units|ERROR|panicked" "$log" || true
  if [ "$rc" -ne 0 ]; then
    tail -40 "$log" >&2
    echo "fuzz-short: $target failed (exit $rc); inputs in fuzz/artifacts/$target/" >&2
    exit 1
  fi
  rm -f "$log"
done
echo "fuzz-short: no crashes"
