#!/usr/bin/env python3
"""The daemon on a live vcan0 (run it through tests/vcan/with-vcan.sh; benches/compare.py does):

    tests/vcan/with-vcan.sh python3 benches/daemon_vcan.py --log bus.log --json out.json

In one environment (natively or inside the QEMU TCG VM) it measures, in this order:
  1. the idle system's CPU (all processes, /proc/stat) over --idle seconds, % of one core;
  2. the bare vcan round trip of a python-can echo (tests/vcan/bench_echo.py);
  3. `roadmu run --config` (the default config on vcan0) while tests/vcan/inject.py replays
     --log (4 corners x 1 kHz, 14 input messages per ms) in real time for --seconds: the
     daemon's CPU (utime+stime from /proc/<pid>/stat over the injection window, % of one
     core), its peak RSS (VmHWM), and the frame-in -> estimate-out latency from a `candump -L`
     capture (kernel receive timestamps): for every ROADMU_FRICTION_FL frame (0x300), the time
     since the last input frame before it; then SIGTERM -> exit (pidfd).
Prints and writes the figures as JSON. A benchmark, not a test: it asserts nothing.
"""

import argparse
import json
import os
import select
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests" / "vcan"))
from daemon_proc import write_config  # noqa: E402

HZ = os.sysconf("SC_CLK_TCK")
INPUT_IDS = {0x110, 0x111, 0x112, 0x113, 0x120, 0x121, 0x122, 0x123, 0x130, 0x131, 0x140,
             0x150, 0x160, 0x161}
OUTPUT_ID = 0x300


def busy_jiffies():
    f = open("/proc/stat").readline().split()[1:]
    v = [int(x) for x in f]
    return sum(v) - v[3] - v[4]  # all minus idle and iowait


def proc_cpu(pid):
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / HZ  # utime, stime


def proc_hwm_kb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return 0


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * (len(xs) - 1)))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", required=True, help="candump -L log to inject (roadmu simulate)")
    ap.add_argument("--seconds", type=float, default=20.0, help="injection time")
    ap.add_argument("--idle", type=float, default=20.0, help="idle-CPU window, s")
    ap.add_argument("--echo-count", type=int, default=1000)
    ap.add_argument("--channel", default="vcan0")
    ap.add_argument("--json")
    args = ap.parse_args()
    roadmu = REPO / "target" / "release" / "roadmu"
    out = {"in_vm": bool(os.environ.get("ROADMU_VCAN_VM")), "kernel": os.uname().release,
           "seconds": args.seconds, "idle_s": args.idle}

    time.sleep(2.0)  # let the boot settle
    b0, t0 = busy_jiffies(), time.monotonic()
    time.sleep(args.idle)
    out["idle_cpu_pct"] = 100.0 * (busy_jiffies() - b0) / HZ / (time.monotonic() - t0)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        echo_json = tmp / "echo.json"
        subprocess.run([sys.executable, str(REPO / "tests/vcan/bench_echo.py"), "--channel",
                        args.channel, "--count", str(args.echo_count), "--json", str(echo_json)],
                       check=True, stdout=subprocess.DEVNULL)
        echo = json.loads(echo_json.read_text())
        out.update(echo_p50_us=echo["p50_us"], echo_p99_us=echo["p99_us"], echo_n=echo["count"])

        cfg = write_config(tmp / "roadmu.toml", args.channel)
        capture = tmp / "capture.log"
        dump = subprocess.Popen(["candump", "-L", args.channel], stdout=capture.open("w"))
        daemon = subprocess.Popen([str(roadmu), "-q", "run", "--config", str(cfg)],
                                  stderr=(tmp / "daemon.log").open("w"))
        time.sleep(1.5)
        if daemon.poll() is not None:
            raise SystemExit(f"roadmu run exited {daemon.returncode}: "
                             + (tmp / "daemon.log").read_text()[-2000:])
        c0, w0 = proc_cpu(daemon.pid), time.monotonic()
        inj = subprocess.run([sys.executable, str(REPO / "tests/vcan/inject.py"), "--log",
                              args.log, "--channel", args.channel, "--duration",
                              str(args.seconds), "--quiet", "--report", str(tmp / "inj.json")])
        c1, w1 = proc_cpu(daemon.pid), time.monotonic()
        out["roadmu_rss_kb"] = proc_hwm_kb(daemon.pid)
        # SIGTERM -> exit: a pidfd becomes readable when the process has exited.
        pidfd = os.pidfd_open(daemon.pid)
        t_term = time.monotonic()
        daemon.send_signal(signal.SIGTERM)
        select.select([pidfd], [], [], 10.0)
        out["sigterm_exit_ms"] = (time.monotonic() - t_term) * 1e3
        os.close(pidfd)
        out["roadmu_exit"] = daemon.wait(10)
        time.sleep(0.2)
        dump.send_signal(signal.SIGINT)
        dump.wait(5)
        out["inject_exit"] = inj.returncode
        out["roadmu_cpu_pct"] = 100.0 * (c1 - c0) / (w1 - w0)
        out["daemon_summary"] = (tmp / "daemon.log").read_text()[-600:]

        inputs, outputs = [], []
        for line in capture.open():
            parts = line.split()
            if len(parts) < 3:
                continue
            t = float(parts[0].strip("()"))
            fid = int(parts[2].split("#")[0], 16)
            if fid in INPUT_IDS:
                inputs.append(t)
            elif fid == OUTPUT_ID:
                outputs.append(t)
        # Only estimates sent while inputs were flowing (after the injection the outputs go on
        # cyclically with stale inputs): latency = t_out - the last input frame before it.
        lat, k = [], 0
        t_first, t_last = (inputs[0], inputs[-1]) if inputs else (0.0, 0.0)
        for t in outputs:
            if not t_first < t <= t_last:
                continue
            while k + 1 < len(inputs) and inputs[k + 1] <= t:
                k += 1
            lat.append((t - inputs[k]) * 1e6)
        n_in = len(inputs)
        out["input_frames"] = n_in
        out["input_hz"] = n_in / (t_last - t_first) if n_in > 1 else 0.0
        out["outputs"] = len(lat)
        out["latency_n"] = len(lat)
        out["latency_p50_us"] = statistics.median(lat) if lat else float("nan")
        out["latency_p99_us"] = pct(lat, 0.99) if lat else float("nan")
    print(json.dumps(out, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
