"""End-to-end: the daemon (`roadmu run --config`) on vcan0 through the real kernel CAN stack.

Inputs, replayed in real time by inject.py and prepared natively by prepare.py: case 1 replays
scenario 1 of `roadmu simulate` (bus.log, truth.csv) and skips, naming what is missing, while the
simulator is not there; the other cases need live inputs but not their dynamics, so they replay
scenario 1 when it exists and else the steady drive of steadydrive.py (truth: ζ = 0, μ = Cr).
Outputs: captured with `candump -L`, decoded with cantools from dbc/roadmu.dbc. Every case skips
while the daemon (`roadmu run --config`) is missing; none fakes a pass.

Under QEMU TCG everything runs ~30× slower than natively and frames arrive in bursts (the
injector wakes every ~0.5 ms), so bounds here are loose on purpose: these cases prove the real
path (sockets, filters, timestamps, signals, interface loss), not the observer's accuracy, which
the observer's own tests pin down. Figures (jitter, recovery and resume times, RSS) are recorded
with `measure()` and printed at the end of the run.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import e2e_p01
import estimates
import steadydrive
from conftest import CHANNEL, Capture, measure, run_inject
from daemon_proc import Daemon, missing_daemon, write_config
from prepare import REPO, e2e_data, steady_data

# Input rate. Natively the DBC's 1 ms. Under QEMU TCG a 2-core host cannot carry 14 000 frames/s
# in real time through injector, kernel and daemon (the daemon's 3-cycle timeout is 3 ms, shorter
# than TCG's scheduling hiccups), so there every case sends every 10th frame (inject.py
# --decimate: counters renumbered, CRCs recomputed) and the daemon's DBC copy and observer rate say
# 10 ms: the same code path at a tenth of the rate.
INPUT_CYCLE_MS = int(os.environ.get("ROADMU_E2E_INPUT_CYCLE_MS", "10" if os.environ.get("ROADMU_VCAN_VM") else "1"))
# Input timeout of the cases that do not test it (all but case 2, which keeps the default 3):
# in the VM 10 cycles, because a loaded host deschedules the guest for tens of ms at a time.
TIMEOUT_CYCLES = "10" if os.environ.get("ROADMU_VCAN_VM") else "3"
OUTPUT_FILTER = "300:7C0"  # candump filter: the output messages 0x300..0x33F
OUTPUT_LINE = re.compile(r" 3[0-3][0-9A-F]#")  # one of them in candump -L text
REPLAY_S = 8.0  # seconds of scenario 1 a case replays (suite time under TCG, see run-suite.sh)
SETTLE_S = 1.0  # estimates are compared from here on: observer convergence (target 0.3 s) + margin
SUSP_FL = 0x110


IN_VM = bool(os.environ.get("ROADMU_VCAN_VM"))
# Seen on 2026-12-14 (branch daemon 0e46af8, host load 5-11): in the TCG VM the daemon's residual
# test flagged corner estimates not_converged in ~50-60 % of the output frames (frames reach it in
# bursts, so its receive-time sample times jittered by tens of ms), while `roadmu replay` of the
# same 10 ms inputs is 98.7 % valid. Fixed (s2-vcan): sample times come from the E2E alive
# counters (src/gateway/sender_clock.rs), and case 1 passes in the VM (99 % valid, host load 14).
# Left: at host load >= 10 the guest is descheduled for longer than case 2's 3-cycle (30 ms)
# timeout, so the whole bus times out, the observer re-initializes, and FL is valid in only ~70 %
# of the second before the stop (seen 21:15, load 13.8). Natively these cases assert as written.
# The host's load per CPU just before the VM booted (run-suite.sh measures it: the guest cannot
# see the host's scheduler). Above LOADED_PER_CPU the TCG guest is descheduled for longer than an
# input timeout at times, which these real-time cases cannot tell from a stopped sender; there they
# are non-strict xfail and the load is printed with the figures. On an idle host (CI) and natively
# they assert as written.
HOST_LOAD_PER_CPU = float(os.environ.get("ROADMU_HOST_LOAD_PER_CPU", "0"))
LOADED_PER_CPU = 2.5  # seen: load 7 on 2 CPUs (3.5) passes cases 2, 4, 5 only sometimes, load 11+ fails them
HOST_LOADED = IN_VM and HOST_LOAD_PER_CPU > LOADED_PER_CPU
VM_CONVERGENCE = pytest.mark.xfail(HOST_LOADED, strict=False, reason=(
    f"host load {HOST_LOAD_PER_CPU:.1f} per CPU > {LOADED_PER_CPU}: in the TCG VM, reception gaps "
    "longer than the input timeout re-initialize the observer; see the comment at VM_CONVERGENCE"))
VM_FLOOD = pytest.mark.xfail(HOST_LOADED, strict=False, reason=(
    f"host load {HOST_LOAD_PER_CPU:.1f} per CPU > {LOADED_PER_CPU}: in the TCG VM the output cycle "
    "slips during a cangen -g 0 flood (s2-vcan a22b8f0 at host load ~7 on 2 CPUs passes: median "
    "10.25 ms, p99 36 ms; at ~11 not: median 16.9-17.3 ms, p99 44-66 ms); RSS stays flat either way"))


@pytest.fixture(scope="module")
def daemon_available():
    why = missing_daemon()
    if why:
        pytest.skip(why)


@pytest.fixture(scope="module")
def scenario1(daemon_available):
    """Scenario 1 of `roadmu simulate` (bus.log, truth.csv)."""
    path, why = e2e_data()
    if path is None:
        pytest.skip(f"no simulated drive of scenario 1 to replay (`roadmu simulate`): {why}")
    return path


@pytest.fixture(scope="module")
def drive(daemon_available):
    """The drive for the cases that need live inputs but not its dynamics: scenario 1 when it
    is there, else the steady drive (prepare.py writes it always)."""
    path, _ = e2e_data()
    if path is None:
        path = steady_data()
        if not (path / "bus.log").exists():
            pytest.fail(f"no {path}/bus.log: run tests/vcan/run-suite.sh (it runs prepare.py)")
    measure("drive of cases 2-7", path.name)
    return path


@pytest.fixture(scope="module")
def db():
    return estimates.database()


@pytest.fixture
def daemon(request, vcan0, daemon_available, tmp_path):
    timeout = getattr(request, "param", TIMEOUT_CYCLES)
    config = write_config(tmp_path / "roadmu.toml", vcan0, INPUT_CYCLE_MS, timeout_cycles=timeout)
    measure("input cycle of the cases (ms)", INPUT_CYCLE_MS)
    with Daemon(config, tmp_path / "daemon.log") as d:
        d.wait_ready()
        yield d
        if not d.alive():
            pytest.fail(f"the daemon died (status {d.proc.returncode}):\n{d.output()[-3000:]}")


def wait_for_output(cap: Capture, timeout_s: float = 30.0) -> float:
    """Seconds until the first output frame shows up in the capture (the daemon is sending)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if OUTPUT_LINE.search(cap.path.read_text()):
            return time.monotonic() - t0
        time.sleep(0.05)
    raise AssertionError(f"no output frame (0x300..0x31F) on {cap.channel} within {timeout_s} s")


def replay(drive, *args: str, start: float = 0.0, duration: float = REPLAY_S) -> dict:
    return run_inject("--log", str(drive / "bus.log"), "--channel", CHANNEL, "--decimate", str(INPUT_CYCLE_MS),
                      "--start", str(start), "--duration", str(duration), *args)


REASONS = {0: "not_converged", 1: "low_load", 2: "low_speed", 3: "saturated", 4: "input_fault", 5: "lift_off",
           8: "input_init", 9: "input_timeout", 10: "input_invalid", 11: "initializing"}  # src/gateway/reason.rs


def why_invalid(out: dict, corner: str) -> str:
    """How often each RoadmuReason bit was set in the corner's ROAD frames (for failure messages)."""
    bits = out[f"ROADMU_ROAD_{corner}"].signals[f"RoadmuReason_{corner}"].astype(int)
    shares = [f"{name} {np.mean((bits >> k) & 1):.0%}" for k, name in REASONS.items() if ((bits >> k) & 1).any()]
    return f"{corner} invalid because: " + (", ".join(shares) or "no reason bit set")


def valid(series: estimates.Series, corner: str, kind: str = "Friction") -> np.ndarray:
    return series.signals[f"{kind}Valid_{corner}"] > 0.5


def true_mu(drive, corner: str, t_sim: np.ndarray) -> np.ndarray:
    """μ of the drive's truth at drive times t_sim: truth.csv, or Cr for the steady drive."""
    if (drive / "truth.csv").exists():
        truth = estimates.read_truth(drive / "truth.csv")
        return np.interp(t_sim, truth["t_s"], truth[f"{corner}_mu"])
    return np.full(len(t_sim), steadydrive.rolling_resistance())


def sim_time(t_unix: np.ndarray, report: dict, start: float) -> np.ndarray:
    """Capture times as drive times (s from the log's first frame), via the injector's t0."""
    return (t_unix - report["t0_unix"]) + start


# --- (1) estimates vs truth -------------------------------------------------------------------


def test_1_replay_estimates_match_truth(daemon, scenario1, db, tmp_path):
    with Capture(tmp_path / "out.log", CHANNEL, filters=[OUTPUT_FILTER]) as cap:
        report = replay(scenario1)
    out = estimates.decode(*cap.frames(), db)
    truth = estimates.read_truth(scenario1 / "truth.csv")
    static_load_n = steadydrive.static_load_n()
    for corner in estimates.CORNERS:
        fr = out[f"ROADMU_FRICTION_{corner}"]
        rd = out[f"ROADMU_ROAD_{corner}"]
        for series, kind, sig, col, bound, why in (
            # μ: 4× the observer issue's RMSE target (0.025): TCG's bursty frame timing (offline
            # at the VM's 10 ms inputs roadmu replay gives 0.023 front, 0.001 rear).
            (fr, "Friction", f"Mu_{corner}", f"{corner}_mu", 0.1, "μ RMSE"),
            # ζ: 5× the target (10 % of the profile RMS), same reason (offline at 10 ms: 6.6 %).
            (rd, "Road", f"Zeta_{corner}", f"{corner}_zeta_m", 0.5, "ζ RMSE / ζ RMS"),
        ):
            ts = sim_time(series.t, report, 0.0)
            ref = np.interp(ts, truth["t_s"], truth[col])
            fn = np.interp(ts, truth["t_s"], truth[f"{corner}_fn_n"])
            # As the observer issue scores μ: only where the true load exceeds 1/4 of static
            # (μ = Fx/Fn means nothing near lift-off; truth μ is NaN at Fn = 0).
            scored = (ts > SETTLE_S) & (ts < REPLAY_S) & np.isfinite(ref) & (fn > 0.25 * static_load_n)
            ok = valid(series, corner, kind) & scored
            share = ok.sum() / max(1, scored.sum())
            measure(f"case1 valid share {kind} {corner}", round(float(share), 3))
            # Most frames after convergence must be valid, or the comparison below says little.
            assert share >= 0.8, f"{corner}: only {share:.0%} of the {kind} frames valid; {why_invalid(out, corner)}"
            err = series.signals[sig][ok] - ref[ok]
            rmse = float(np.sqrt(np.mean(err**2)))
            value = rmse if sig.startswith("Mu") else rmse / float(np.sqrt(np.mean(ref[ok] ** 2)))
            measure(f"case1 {why} {corner}", round(value, 4))
            assert value <= bound, f"{corner}: {why} = {value:.4f} > {bound}"


# --- (2) input timeout and recovery -------------------------------------------------------------


@VM_CONVERGENCE
@pytest.mark.parametrize("daemon", ["3"], indirect=True, ids=["timeout_3_cycles"])
def test_2_stopped_input_invalidates_within_3_cycles_then_recovers(daemon, drive, db, tmp_path):
    gap_start, gap = 3.0, 1.0
    with Capture(tmp_path / "out.log", CHANNEL, filters=[OUTPUT_FILTER, f"{SUSP_FL:03X}:7FF"]) as cap:
        replay(drive, "--stop", f"0x{SUSP_FL:X}@{gap_start}+{gap}", duration=gap_start + gap + 3.0)
    frames, t_first = cap.frames()
    t_in = t_first + frames.t[frames.ids() == SUSP_FL]
    k = int(np.argmax(np.diff(t_in)))
    last_before, first_after = t_in[k], t_in[k + 1]
    assert first_after - last_before > 0.9 * gap  # the injector really made the gap
    out = estimates.decode(frames, t_first, db)
    fl = out["ROADMU_FRICTION_FL"]
    ok = valid(fl, "FL")
    before = (fl.t < last_before) & (fl.t > last_before - 1.0)
    # The precondition: FL valid before the stop (80 %: TCG hiccups, and the drive's own dynamics).
    assert ok[before].mean() >= 0.8, f"FL valid in only {ok[before].mean():.0%} of the second before the stop; {why_invalid(out, 'FL')}"
    invalid_after = np.flatnonzero((fl.t > last_before) & ~ok)
    assert len(invalid_after), "FL never went invalid while SUSP_FL was stopped"
    detect_s = float(fl.t[invalid_after[0]] - last_before)
    measure("case2 FL invalid after the input stopped (s)", round(detect_s, 3))
    # Invalid within 3 input cycles (the timeout), shown by the next output frame (one output
    # cycle, 10 ms); 20 ms more for TCG's scheduling of injector, daemon and candump.
    assert detect_s <= 3 * INPUT_CYCLE_MS / 1e3 + 0.010 + 0.020, f"FL still valid {detect_s:.3f} s after SUSP_FL stopped"
    gap_frames = (fl.t > fl.t[invalid_after[0]]) & (fl.t < first_after)
    assert not ok[gap_frames].any(), "FL became valid again while SUSP_FL was still stopped"
    for corner in ("FR", "RL", "RR"):  # their inputs never stopped
        s = out[f"ROADMU_FRICTION_{corner}"]
        inside = (s.t > last_before + 0.1) & (s.t < first_after)
        share = float(valid(s, corner)[inside].mean())
        measure(f"case2 {corner} valid during the gap (share of frames)", round(share, 3))
        # Unaffected: valid in 80 % of the frames at least; under TCG a scheduling hiccup longer
        # than the 3-cycle timeout times every input out for a moment (seen: 60 ms at load 10).
        assert share >= 0.8, f"{corner} invalid in {1 - share:.0%} of the gap though its inputs ran"
    back = np.flatnonzero((fl.t > first_after) & ok)
    assert len(back), "FL never became valid again after SUSP_FL came back"
    recovery = float(fl.t[back[0]] - first_after)
    measure("case2 FL recovery after the input came back (s)", round(recovery, 3))


# --- (3) corrupted and malformed frames ---------------------------------------------------------


def test_3_corrupted_frames_dropped_and_counted_estimates_unaffected(daemon, drive, db, tmp_path):
    window = 10 * INPUT_CYCLE_MS / 1e3  # 10 frames of each faulted message
    faults = ["--corrupt-crc", f"0x120@2+{window}", "--corrupt-counter", f"0x130@3+{window}",
              "--wrong-dlc", f"0x140@4+{window}", "--dlc", "4", "--unknown-ids", "@1+5"]
    with Capture(tmp_path / "out.log", CHANNEL, filters=[OUTPUT_FILTER]) as cap:
        report = replay(drive, *faults, duration=7.0)
        time.sleep(0.5)  # one more status cycle after the last fault
    assert report["crc_corrupted"] == 10 and report["counter_corrupted"] == 10 and report["dlc_changed"] == 10
    out = estimates.decode(*cap.frames(), db)
    status = out["ROADMU_STATUS"].signals
    e2e_errors = int(status["E2EErrors"][-1])
    dropped = int(status["FramesDropped"][-1])
    measure("case3 E2EErrors / FramesDropped at the end", f"{e2e_errors} / {dropped}")
    # Every corrupted frame is an E2E error (10 CRC + 10 counter); the wrong-length ones are
    # dropped too (FramesDropped counts both kinds).
    assert e2e_errors >= 20
    assert dropped >= e2e_errors + 10
    for corner in estimates.CORNERS:
        fr = out[f"ROADMU_FRICTION_{corner}"]
        ts = sim_time(fr.t, report, 0.0)
        # After every fault window and the recovery from it, until the injector stops (the
        # capture runs on while candump catches up, with every input timed out).
        late = (ts > 5.0) & (ts < 7.0)
        share = float(valid(fr, corner)[late].mean())
        measure(f"case3 {corner} valid after the faults (share of frames)", round(share, 3))
        # 80 %: TCG hiccups and the drive's own dynamics (scenario 1 natively: 98.6 % valid).
        assert share >= 0.8, f"{corner} valid in only {share:.0%} of the frames after the faults; {why_invalid(out, corner)}"
        err = fr.signals[f"Mu_{corner}"][late] - true_mu(drive, corner, ts[late])
        err = err[np.isfinite(err)]  # truth μ is NaN where the tire lifts off (Fn = 0)
        rmse = float(np.sqrt(np.mean(err**2)))
        measure(f"case3 μ RMSE after the faults {corner}", round(rmse, 4))
        assert rmse <= 0.1  # the same loose bound as case 1: no corrupted value got through


# --- (4) interface deleted and re-created -------------------------------------------------------


def ip(*args: str) -> None:
    subprocess.run(["ip", "link", *args], check=True, capture_output=True)


@VM_CONVERGENCE
def test_4_vcan_deleted_and_recreated_daemon_resumes(daemon, drive, db, tmp_path):
    import os

    if os.geteuid() != 0:
        pytest.skip("deleting and re-creating vcan0 needs root (CAP_NET_ADMIN)")
    with Capture(tmp_path / "before.log", CHANNEL, filters=[OUTPUT_FILTER]) as cap:
        replay(drive, duration=3.0)
    assert len(cap.frames()[0]) > 0
    ip("delete", "dev", CHANNEL)
    time.sleep(1.0)
    ip("add", "dev", CHANNEL, "type", "vcan")
    ip("set", "up", CHANNEL)
    t_up = time.monotonic()
    cap2 = Capture(tmp_path / "after.log", CHANNEL, filters=[OUTPUT_FILTER]).start()
    resume_at, resume_s = 4.0, 4.0  # drive time replayed after vcan0 is back
    report: dict = {}
    injector = threading.Thread(target=lambda: report.update(replay(drive, start=resume_at, duration=resume_s)))
    try:
        injector.start()
        try:
            wait_for_output(cap2)
        except AssertionError as e:
            raise AssertionError(f"{e}; daemon log:\n{daemon.output()[-3000:]}") from None
        resume = time.monotonic() - t_up
        injector.join()
    finally:
        cap2.stop()
    assert daemon.alive(), "the daemon exited when vcan0 went away"
    measure("case4 outputs resumed after vcan0 came back (s)", round(resume, 3))
    out = estimates.decode(*cap2.frames(), db)
    fl = out["ROADMU_FRICTION_FL"]
    losses = out["ROADMU_COUNTERS"].signals["InterfaceLosses"]
    measure("case4 InterfaceLosses (ROADMU_COUNTERS) at the end", int(losses[-1]))
    assert losses[-1] >= 1, "the interface loss is counted on the bus"
    # The last second of the replay (drive time): after it the inputs stop and time out, and the
    # capture goes on until the injector's thread is joined.
    ts = sim_time(fl.t, report, resume_at)
    last_s = (ts > resume_at + resume_s - 1.0) & (ts <= resume_at + resume_s)
    share = float(valid(fl, "FL")[last_s].mean())
    measure("case4 FL valid in the last second of the replay (share of frames)", round(share, 3))
    assert share >= 0.8, (f"FL estimates not valid again after the interface returned: {why_invalid(out, 'FL')}; "
                          "daemon log (no Timeout lines):\n"
                          + "\n".join(line for line in daemon.output().splitlines()[-400:] if "Timeout" not in line)[-4000:])  # as case 3


# --- (5) flood ---------------------------------------------------------------------------------


@VM_FLOOD
def test_5_flood_memory_bounded_cycle_kept(daemon, drive, db, tmp_path):
    flood_at, flood_s = 2.0, 5.0
    rss: list[tuple[float, int]] = []
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            rss.append((time.monotonic(), daemon.rss_kib()))
            time.sleep(0.2)

    with Capture(tmp_path / "out.log", CHANNEL, filters=[OUTPUT_FILTER]) as cap:
        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        injector = threading.Thread(target=replay, args=(drive,), kwargs={"duration": flood_at + flood_s + 1.0})
        injector.start()
        time.sleep(flood_at)
        t_flood = time.monotonic()
        wall_flood = time.time()
        # The flooding node is another ECU on a real bus: niced here, so it competes with the
        # daemon for the bus and the socket path, not for the daemon's CPU (on vcan both run on
        # the same machine).
        cangen = subprocess.Popen(["nice", "-n", "19", "cangen", CHANNEL, "-g", "0"], stderr=subprocess.DEVNULL)
        time.sleep(flood_s)
        cangen.terminate()
        cangen.wait()
        injector.join()
        stop.set()
        sampler.join()
    assert daemon.alive(), "the daemon died in the flood"
    before = [kib for t, kib in rss if t < t_flood]
    during = [kib for t, kib in rss if t >= t_flood]
    growth = max(during) - before[-1]
    measure("case5 RSS before / max during flood (KiB)", f"{before[-1]} / {max(during)}")
    # Bounded: 4 MiB. A queue holding the flood would grow by far more (cangen -g 0 sends
    # tens of thousands of 16-byte frames per second, ~1 MB/s of frames plus bookkeeping).
    assert growth <= 4096, f"RSS grew by {growth} KiB during the flood"
    frames, t_first = cap.frames()
    # cangen's random IDs hit 0x300..0x31F too: keep the frames that are the daemon's (8 bytes
    # and a valid P01 CRC; a random frame passes both with odds 1/9 · 1/256).
    ours = (frames.length == 8) & (e2e_p01.crc_many(e2e_p01.AUTOSAR, frames.ids(), frames.data[:, :8]) == frames.data[:, 0])
    measure("case5 cangen frames in the output ID range", int((~ours).sum()))
    out = estimates.decode(frames.select(ours), t_first, db)
    fl = out["ROADMU_FRICTION_FL"]
    inside = (fl.t >= wall_flood) & (fl.t <= wall_flood + flood_s)
    periods = np.diff(fl.t[inside]) * 1e3
    cycle_ms = 10.0  # GenMsgCycleTime of ROADMU_FRICTION_FL
    measure("case5 FL output period in the flood: median / p99 / max (ms)",
            f"{np.median(periods):.2f} / {np.percentile(periods, 99):.2f} / {periods.max():.2f}")
    # Cycle kept: 80 % of the due frames sent during the flood (TCG, 2 vCPUs shared with cangen
    # and the injector), and a median period within 20 % of the cycle time.
    assert inside.sum() >= 0.8 * flood_s * 1e3 / cycle_ms
    assert abs(np.median(periods) - cycle_ms) <= 0.2 * cycle_ms


# --- (6) SIGTERM -------------------------------------------------------------------------------


def test_6_sigterm_exits_0_within_1_s(vcan0, daemon_available, tmp_path):
    config = write_config(tmp_path / "roadmu.toml", vcan0, INPUT_CYCLE_MS)
    with Capture(tmp_path / "out.log", vcan0, filters=[OUTPUT_FILTER]) as cap, \
            Daemon(config, tmp_path / "daemon.log") as d:
        d.wait_ready()
        wait_for_output(cap)
        rc, elapsed = d.stop(signal.SIGTERM)
    measure("case6 SIGTERM to exit (s)", round(elapsed, 3))
    assert rc == 0, f"exit status {rc} after SIGTERM:\n{d.output()[-2000:]}"
    assert elapsed <= 1.0  # the requirement (systemd's own target is 100 ms natively)


# --- (7) output cycle times --------------------------------------------------------------------


def test_7_candump_shows_outputs_at_their_cycle_time(daemon, drive, db, tmp_path):
    with Capture(tmp_path / "out.log", CHANNEL, filters=[OUTPUT_FILTER]) as cap:
        replay(drive, duration=4.0)
    out = estimates.decode(*cap.frames(), db)
    configured = set(re.findall(r"(?m)^\[outputs\.(\w+)\]", (REPO / "config" / "roadmu.toml").read_text()))
    for msg in estimates.output_messages(db):
        if msg.name not in configured:
            continue  # in the DBC, not sent by the default config
        cycle_ms = float(msg.cycle_time)
        assert msg.name in out, f"{msg.name} never appeared on {CHANNEL}"
        periods = estimates.intervals(out[msg.name]) * 1e3
        med = float(np.median(periods))
        measure(f"case7 {msg.name} period median / p99 (ms, cycle {cycle_ms:g})",
                f"{med:.2f} / {np.percentile(periods, 99):.2f}")
        # Median within 10 % of the DBC cycle time: robust to TCG's scheduling bursts, while a
        # daemon sending at a wrong rate (e.g. per input frame, or per tick) is far outside.
        assert abs(med - cycle_ms) <= 0.1 * cycle_ms, f"{msg.name}: median period {med:.2f} ms"
