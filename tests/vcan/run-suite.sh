#!/usr/bin/env bash
# The vcan end-to-end suite (tests/run-all.sh calls it): every tests/vcan/test_*.py, in one pytest
# run with a live vcan0 — natively if this kernel has vcan, else in the QEMU VM (one boot).
#
#     tests/vcan/run-suite.sh              # all cases
#     tests/vcan/run-suite.sh -k flood     # extra arguments go to pytest
#
# Before the VM boots it prepares, natively (simulation under TCG would be ~30× slower), what the
# cases replay: `roadmu simulate` of scenario 1 into target/vcan-e2e/ (when roadmu has simulate).
# It needs the release binary: tests/run-all.sh builds it (cargo build --release).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd -P)
repo=$(cd "$here/../.." && pwd -P)
cd "$repo"
PY=${ROADMU_PYTHON:-$(python3 -c 'import sys; print(sys.executable)')}
export ROADMU_PYTHON=$PY
export ROADMU_BIN=${ROADMU_BIN:-$repo/target/release/roadmu}
export ROADMU_E2E_DIR=${ROADMU_E2E_DIR:-$repo/target/vcan-e2e}
start=$(date +%s)

"$PY" "$here/prepare.py"
# The host's 1-minute load per CPU before the VM starts: the real-time cases relax (non-strict
# xfail) only above 2.5, i.e. when other work shares the host (test_e2e_daemon.py, HOST_LOADED).
ROADMU_HOST_LOAD_PER_CPU=$(awk -v n="$(nproc)" '{ printf "%.2f", $1 / n }' /proc/loadavg)
export ROADMU_HOST_LOAD_PER_CPU
echo "vcan suite: host load per CPU before the VM: $ROADMU_HOST_LOAD_PER_CPU"

status=0
"$here/with-vcan.sh" "$PY" -m pytest -q -rsxX -p no:cacheprovider "$here" "$@" || status=$?
echo "vcan suite: $(( $(date +%s) - start )) s"
exit "$status"
