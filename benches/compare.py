#!/usr/bin/env python3
"""roadmu side by side with the tools a chassis engineer would otherwise use, in one run on the
same inputs: medians over repeated runs and ratios (issue 8). Prints a Markdown report for
BENCHMARKS.md. A benchmark, not a test: it asserts nothing about speed.

    python3 benches/compare.py                 # everything (~15 min on 2 cores), report on stdout
    python3 benches/compare.py --quick         # smaller inputs, fewer repeats (~3 min)
    python3 benches/compare.py --only decode,observer,replay,daemon,criterion
    python3 benches/compare.py --replay-log hour/bus.log   # reuse a simulated hour

Sections:
  decode     1 M-frame candump log: `roadmu decode` vs `cantools decode` vs opendbc's CANParser
             (benches/compare_decode.py does the work; this script calls it).
  observer   VehicleObserver::step, timed by the bench binary examples/observer_steps.rs on the
             plant's 4-corner scenario 2 (30 s at 1 kHz), vs a NumPy implementation of the same
             equations written below (vectorised over the 4 corners, as a researcher would
             prototype it), driven by the same measurements; the NumPy estimates are checked
             against roadmu's before the ratio is printed.
  replay     `roadmu replay` of one hour of 4-corner driving at 1 kHz inputs (a 3600 s motorway
             scenario generated with `roadmu simulate`): wall time and x real time.
  daemon     `roadmu run --sim --realtime` natively (CPU %, RSS); then, through
             tests/vcan/with-vcan.sh (natively when the kernel has vcan, else in the QEMU VM),
             benches/daemon_vcan.py: idle CPU, `roadmu run --config` on vcan0 fed 4 corners x
             1 kHz by inject.py, CPU %, RSS, frame-in -> estimate-out latency vs a python-can echo.
  criterion  `cargo bench` of codec, observer, plant, roughness with short measurement times.
"""

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROADMU = os.path.join(REPO, "target", "release", "roadmu")
STEPS_BIN = os.path.join(REPO, "target", "release", "examples", "observer_steps")
CORNERS = ("FL", "FR", "RL", "RR")
sys.path.insert(0, os.path.join(REPO, "benches"))


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def sh(cmd, **kw):
    return subprocess.run(cmd, check=True, text=True, capture_output=True, cwd=REPO, **kw)


GNU_TIME = "/usr/bin/time"


def timed(cmd, stdout=subprocess.DEVNULL):
    """(wall s, CPU s user+sys, max RSS KiB) of one run of cmd. The RSS comes from GNU time
    when it is installed: wait4's ru_maxrss of a child of this Python process also counts the
    forked Python image before exec (~200 MB here with NumPy loaded), which hid the real peak
    of small processes."""
    wrap = [GNU_TIME, "-f", "maxrss_kb=%M"] if os.path.exists(GNU_TIME) else []
    t0 = time.perf_counter()
    proc = subprocess.Popen(wrap + cmd, stdout=stdout, stderr=subprocess.PIPE, cwd=REPO)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode()
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{err}")
    rss = re.findall(r"maxrss_kb=(\d+)", err)
    return wall, ru.ru_utime + ru.ru_stime, int(rss[-1]) if rss else ru.ru_maxrss


def machine():
    model = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                  if ln.startswith("model name")), "?")
    return {
        "nproc": sh(["nproc"]).stdout.strip(),
        "cpu": model,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "uptime": sh(["uptime"]).stdout.strip(),
        "commit": sh(["git", "rev-parse", "--short", "HEAD"]).stdout.strip(),
    }


def med(xs):
    return statistics.median(xs)


# ---------------------------------------------------------------------------------------------
# 1. decode
# ---------------------------------------------------------------------------------------------

def bench_decode(args, rows):
    import cantools
    import compare_decode as cd

    frames = 200_000 if args.quick else 1_000_000
    dbc = "hyundai_2015_ccan.dbc"
    path = os.path.join(cd.DBC_DIR, dbc)
    db = cantools.database.load_file(path)
    with tempfile.TemporaryDirectory() as tmp:
        logf = os.path.join(tmp, "bus.log")
        msgs, picks, payload, signals = cd.make_log(logf, db, frames, seed=5)
        log(f"decode: {frames} frames, {signals} signals ({dbc})")
        res = {"roadmu decode": [cd.time_cmd([ROADMU, "decode", "--dbc", path, "-"], logf)
                                 for _ in range(args.repeats)]}
        slow = max(1, args.repeats // 2 + 1) if not args.quick else 1
        res["cantools decode"] = [cd.time_cmd(["cantools", "decode", path], logf)
                                  for _ in range(slow)]
        name = os.path.splitext(dbc)[0]
        res["opendbc CANParser (decode only)"] = [
            cd.time_canparser(name, msgs, picks, payload) for _ in range(slow)]
    base = med(c for _, c in res["roadmu decode"])
    for tool, ts in res.items():
        cpu, wall = med(c for _, c in ts), med(w for w, _ in ts)
        rows.append(("decode", f"{tool}, {frames:,} frames ({dbc})", len(ts),
                     f"{frames / cpu:,.0f} frames/s (CPU); {wall:.2f} s wall, {cpu:.2f} s CPU",
                     "1" if tool.startswith("roadmu") else f"{cpu / base:.0f}x slower",
                     "≥ 100x cantools" if tool.startswith("cantools") else ""))
    return res


# ---------------------------------------------------------------------------------------------
# 2. observer: roadmu's step vs a NumPy implementation of the same equations
# ---------------------------------------------------------------------------------------------

def measurements_from_truth(truth_csv, out_csv):
    """The velocity-mode measurement sequence of examples/observer_steps.rs from a truth.csv."""
    with open(truth_csv) as f:
        header = f.readline().strip().split(",")
    col = {n: i for i, n in enumerate(header)}
    cols = ["t_s", "v_m_s", "omega_e_rad_s", "engine_torque_n_m", "gear_ratio"]
    for c in CORNERS:
        cols += [f"{c}_zs_m", f"{c}_zs_dot_m_s", f"{c}_zu_dot_m_s", f"{c}_omega_rad_s",
                 f"{c}_wheel_torque_n_m", f"{c}_fa_n"]
    meas = np.loadtxt(truth_csv, delimiter=",", skiprows=1, usecols=[col[n] for n in cols])
    np.savetxt(out_csv, meas, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    return meas


class NumpyObserver:
    """The step of src/dynamics/observer/corner.rs with its default variants (velocity mode,
    unsprung-momentum road channel, wheel-spin tire channel, first-order hold, implicit
    super-twisting, half-step report alignment, online mass estimate) on NumPy arrays,
    vectorised over the corners. The design (pole placement and the exact discretization
    Φ, Γ0, Γ1) is offline work and is read from the bench binary's design.json; the per-step
    update is written out here from the equations:

      z2 = T·y;  Ψ = ksnl·d³ + bsnl·√|Δv|·sign(Δv);  b = A2·z2 + [0, 0, Fa/ms] + G1·Ψ + L·[zs, żs]
      ẑ1 ← Φ·ẑ1 + Γ0·b_prev + Γ1·(b − b_prev)                                  (S1, eq. 21)
      road:  z = mu·żu/kr,  ż = Fs(ẑ1)/kr + (ζ − zu)      (unknown input: tire deflection)
      tire:  z = J·ωr/r,    ż = Tw/r − Fx                 (unknown input: −Fx)
      engine: z6 = Je·ωe,   ż6 = Te − ΣTw/N + f3
      trapezoidal ∫drift, implicit super-twisting per channel (eq. 15–18, closed form), f̂ = w
      M̂ from M·(v̇ + Cr·g) = ΣF̂x through G² = (a/(s+a))², least squares with forgetting + prior
      ζ̂ = ẑu + ŵ(k+½), F̂x = −ŵ(k+½), F̂n = M̂g/N + kr·ŵ, μ̂ = F̂x(k)/max(F̂n(k), floor), clamps;
      below the load floor (lift-off) ζ̂ is lift_off.rs's conditional mean under the contact bound.
    The residual-based convergence qualifiers are left out (the NumPy side does less work)."""

    VARIANTS = "Velocities/UnsprungMomentum/WheelSpin/Trapezoidal/Implicit"

    def __init__(self, d, n=4):
        if d["variants"] != self.VARIANTS:
            raise RuntimeError(f"NumPy reference implements {self.VARIANTS}, roadmu runs "
                               f"{d['variants']}")
        self.d = d
        a = lambda k: np.array(d[k], dtype=float)  # noqa: E731
        self.A2, self.G1, self.T, self.L = a("a2"), a("g1").ravel(), a("z2_from_y"), a("gain")
        self.Phi, self.Gam0, self.Gam1 = a("phi"), a("gamma0"), a("gamma1")
        self.K = np.array([d["road_gains"], d["tire_gains"]], dtype=float)  # (2, 3): road, tire
        self.Ke = np.array(d["engine_gains"], dtype=float)
        self.n = n
        self.m_nominal = n * (d["sprung_mass_kg"] + d["unsprung_mass_kg"])
        self.h_cached = None

    @staticmethod
    def sta(h, k, z_hat, w, drift, z_meas):
        """Implicit super-twisting step, elementwise (k = [k1, k2, k3] columns); returns
        (ẑ, w, Δw)."""
        k1, k2, k3 = k[..., 0], k[..., 1], k[..., 2]
        r = z_meas - (z_hat + drift + h * w)
        alpha = 1.0 + h * k1 + h * h * k2
        beta = h * k1 * k3 + 1.5 * h * h * k2 * k3
        gamma = 0.5 * h * h * k2 * k3 * k3
        mag = np.abs(r)
        on = mag <= gamma
        excess = np.maximum(mag - gamma, 0.0)
        x = 2.0 * excess / (beta + np.sqrt(beta * beta + 4.0 * alpha * excess))
        s = np.sign(r)
        e_new = np.where(on, 0.0, s * x * x)
        sign_value = np.where(on, np.where(gamma > 0, r / np.where(gamma > 0, gamma, 1.0), 0.0), s)
        root = np.where(on, 0.0, s * x)
        dw = h * k2 * (e_new + 0.5 * k3 * k3 * sign_value + 1.5 * k3 * root)
        return z_meas - e_new, w + dw, dw

    def drive(self, z1, z2, zs, vs, fa, damper):
        d = self.d
        dfl = z1[:, 1] - z1[:, 0]
        psi = d["spring_cubic_n_per_m3"] * dfl * dfl * dfl + damper
        b = z2 @ self.A2.T + np.outer(psi, self.G1) + np.column_stack([zs, vs]) @ self.L.T
        b[:, 2] += fa / d["sprung_mass_kg"]
        return b

    def road_rate(self, z1, dv, damper, fa):
        d = self.d
        dfl = z1[:, 1] - z1[:, 0]
        fs = d["spring_stiffness_n_per_m"] * dfl + d["damping_n_s_per_m"] * dv \
            + d["spring_cubic_n_per_m3"] * dfl * dfl * dfl + damper - fa
        return fs / d["tire_stiffness_n_per_m"]

    def mass_kg(self):
        d = self.d
        if not d["mass_enabled"]:
            return self.m_nominal
        w0 = d["mass_prior_weight"]
        m = (self.sum_phi_y + w0 * self.m_nominal) / (self.sum_phi2 + w0)
        r = d["mass_max_relative_change"]
        return min(max(m, (1.0 - r) * self.m_nominal), (1.0 + r) * self.m_nominal)

    def mass_update(self, h, v, force):
        d = self.d
        if not d["mass_enabled"]:
            return
        a = d["mass_filter_rad_s"]
        if h != self.h_cached:
            self.h_cached = h
            self.mk = 1.0 - math.exp(-a * h)
            self.decay = math.exp(-h / d["mass_forgetting_s"])
        k = self.mk
        self.v1 += k * (v - self.v1)
        self.v2 += k * (self.v1 - self.v2)
        self.f1 += k * (force - self.f1)
        self.f2 += k * (self.f1 - self.f2)
        self.sum_phi_y *= self.decay
        self.sum_phi2 *= self.decay
        accel = a * (self.v1 - self.v2)
        if abs(v) >= d["min_speed_m_s"] and abs(accel) >= d["mass_min_accel_m_s2"]:
            phi = accel + d["rolling_resistance"] * d["gravity_m_s2"]
            self.sum_phi_y += h * phi * self.f2
            self.sum_phi2 += h * phi * phi

    # src/dynamics/observer/lift_off.rs: the road under an airborne tire.
    SPAN_M, MEMORY = 0.5, 100.0
    PRIOR_Q = 2.0 * math.pi * math.pi * 0.01 * 1024e-6

    @staticmethod
    def inverse_mills_ratio(alpha):
        """φ(α)/Φ(α) through the same erfcx fit as lift_off.rs."""
        if alpha > 8.0:
            return 0.0
        x = -alpha / math.sqrt(2.0)

        def scaled(z):
            t = 1.0 / (1.0 + 0.5 * z)
            poly = -1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (0.09678418 + t * (
                -0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 + t * (
                    -0.82215223 + t * 0.17087277))))))))
            return t * math.exp(poly)
        erfcx = scaled(x) if x >= 0.0 else 2.0 * math.exp(x * x) - scaled(-x)
        return math.sqrt(2.0 / math.pi) / erfcx

    def lift_road(self, i, lifted, distance, contact, take_off):
        """One corner's ζ̂: the contact estimate, or in the air the conditional mean below it."""
        st = self.lift[i]
        if not lifted:
            if not math.isnan(st["mean"]):
                st["mean"] = st["anchor"] = math.nan
            if math.isnan(st["anchor"]):
                st["anchor"], st["since"] = contact, 0.0
                return contact
            st["since"] += distance
            if st["since"] >= self.SPAN_M:
                dz = contact - st["anchor"]
                st["n"] = min(st["n"] + 1.0, self.MEMORY)
                st["q"] += (dz * dz / st["since"] - st["q"]) / st["n"]
                st["anchor"], st["since"] = contact, 0.0
            return contact
        if math.isnan(st["mean"]):
            st["mean"], st["var"] = take_off, 0.0
        st["var"] += st["q"] * abs(distance)
        sd = math.sqrt(st["var"])
        if sd == 0.0:
            st["mean"] = min(st["mean"], contact)
            return st["mean"]
        alpha = (contact - st["mean"]) / sd
        lam = self.inverse_mills_ratio(alpha)
        st["mean"] = min(st["mean"] - sd * lam, contact)
        st["var"] *= min(max(1.0 - alpha * lam - lam * lam, 0.0), 1.0)
        return st["mean"]

    def run(self, meas):
        d = self.d
        n = self.n
        self.lift = [dict(q=self.PRIOR_Q, n=0.0, anchor=math.nan, since=0.0, mean=math.nan,
                          var=0.0) for _ in range(n)]
        prev_contact = np.zeros(n)
        out = np.empty((len(meas), 5 * n + 2))
        r_w, je, kr = d["wheel_radius_m"], d["engine_inertia_kg_m2"], d["tire_stiffness_n_per_m"]
        jw, mu_kg, bsnl = d["wheel_inertia_kg_m2"], d["unsprung_mass_kg"], d["damping_sqrt"]
        ahead, ahead_mu = d["report_ahead_steps"], d["ratio_ahead_steps"]
        self.sum_phi_y = self.sum_phi2 = 0.0
        for k, row in enumerate(meas):
            t, v, we, te, gear = row[:5]
            c = row[5:].reshape(n, 6)
            zs, vs, vu, wr, tw, fa = c.T
            gear = gear if np.isfinite(gear) and gear > 0 else d["gear_ratio"]
            y = np.column_stack([zs, vs, vu, r_w * wr - v, np.full(n, we)])
            z2 = y @ self.T.T                                   # (n, 3)
            dv = vs - vu
            damper = bsnl * np.sqrt(np.abs(dv)) * np.sign(dv)
            tire_z, tire_rate = jw * wr / r_w, tw / r_w
            road_z = mu_kg * vu / kr
            edrift = te - tw.sum() / gear
            z6 = je * we
            if k == 0:
                self.z1 = np.column_stack([zs, zs, vs])
                # ẑ, f̂, Δf̂ per channel: road (f̂ = ζ − zu ≈ 0), tire (f̂ = −F̂x ≈ −Tw/r)
                self.zh = np.column_stack([road_z, tire_z])
                self.w = np.column_stack([np.zeros(n), -tire_rate])
                self.dw = np.zeros((n, 2))
                self.prev_rate = np.column_stack([self.road_rate(self.z1, dv, damper, fa),
                                                  tire_rate])
                self.b_prev = self.drive(self.z1, z2, zs, vs, fa, damper)
                force = float(np.sum(-self.w[:, 1]))
                self.v1 = self.v2 = v
                self.f1 = self.f2 = force
                self.ez, self.ew, self.prev_ed = z6, -edrift, edrift
            else:
                h = t - self.t_prev
                b = self.drive(self.z1, z2, zs, vs, fa, damper)
                self.z1 = self.z1 @ self.Phi.T + self.b_prev @ self.Gam0.T \
                    + (b - self.b_prev) @ self.Gam1.T
                self.b_prev = b
                rate = np.column_stack([self.road_rate(self.z1, dv, damper, fa), tire_rate])
                drift = 0.5 * h * (self.prev_rate + rate)
                self.zh, self.w, self.dw = self.sta(h, self.K, self.zh, self.w, drift,
                                                    np.column_stack([road_z, tire_z]))
                self.prev_rate = rate
                ez, ew, _ = self.sta(h, self.Ke, np.array([self.ez]), np.array([self.ew]),
                                     np.array([0.5 * h * (self.prev_ed + edrift)]),
                                     np.array([z6]))
                self.ez, self.ew, self.prev_ed = ez[0], ew[0], edrift
                self.mass_update(h, v, float(np.sum(-self.w[:, 1])))
            h = 0.0 if k == 0 else t - self.t_prev
            self.t_prev = t
            static = self.mass_kg() / n * d["gravity_m_s2"]
            zu = self.z1[:, 0]
            w_road = self.w[:, 0] + ahead * self.dw[:, 0]
            contact = zu + w_road
            load_raw = static - kr * (zu - contact)
            floor = d["load_floor_fraction"] * static
            take_off = prev_contact if h > 0.0 else contact
            road = np.array([self.lift_road(i, load_raw[i] < floor, abs(v) * h, contact[i],
                                            take_off[i]) for i in range(n)])
            prev_contact = contact
            road = np.clip(road, -d["max_abs_road_m"], d["max_abs_road_m"])
            fx = -(self.w[:, 1] + ahead * self.dw[:, 1])
            load = np.maximum(load_raw, floor)
            w_mu = self.w[:, 0] + ahead_mu * self.dw[:, 0]
            den = np.maximum(static - kr * (zu - (zu + w_mu)), floor)
            num = -(self.w[:, 1] + ahead_mu * self.dw[:, 1])
            mu = np.clip(num / den, -d["max_abs_friction"], d["max_abs_friction"])
            out[k, 0] = t
            out[k, 1:1 + 5 * n] = np.column_stack([road, zu, fx, load, mu]).ravel()
            out[k, -1] = self.ew
        return out


def bench_observer(args, rows, tmp):
    sim = os.path.join(tmp, "s2")
    sh([ROADMU, "simulate", "--scenario", "config/scenarios/scenario2_speed_dry_to_snow.toml",
        "--out", sim])
    meas_csv = os.path.join(tmp, "meas.csv")
    meas = measurements_from_truth(os.path.join(sim, "truth.csv"), meas_csv)
    design, est_csv = os.path.join(tmp, "design.json"), os.path.join(tmp, "est_rust.csv")
    reps = 11 if args.quick else 21  # ~10 ms each: cheap; the median rides out the load
    out = sh([STEPS_BIN, meas_csv, "--repeats", str(reps), "--estimates", est_csv,
              "--design", design]).stdout
    ns = float(re.search(r"median_ns_per_step=([\d.]+)", out).group(1))
    rust = np.loadtxt(est_csv, delimiter=",", skiprows=1)
    d = json.load(open(design))
    steps = 3000 if args.quick else 10_000  # NumPy is slow: a prefix of the same sequence
    np_times, est = [], None
    for _ in range(1 if args.quick else 3):
        obs = NumpyObserver(d)
        t0 = time.perf_counter()
        est = obs.run(meas[:steps])
        np_times.append((time.perf_counter() - t0) / steps * 1e9)
    # Fairness check: the same estimates. Tolerance: 1e-6 of each quantity's RMS over the run —
    # the two differ only in floating-point summation order (measured: 2.5e-13 over 10 000
    # steps), so a missed equation (e.g. the mass estimate's update) shows as 1e-4 or more.
    worst = 0.0
    names = [f"{c}_{q}" for c in CORNERS for q in ("road", "zu", "fx", "fn", "mu")] + ["f3"]
    for j, name in enumerate(names, start=1):
        scale = max(np.sqrt(np.mean(rust[:steps, j] ** 2)), 1e-12)
        err = np.max(np.abs(est[:, j] - rust[:steps, j])) / scale
        worst = max(worst, err)
        if err > 1e-6:
            raise RuntimeError(f"NumPy reference differs from roadmu in {name}: {err:.2e} of RMS")
    np_ns = med(np_times)
    log(f"observer: roadmu {ns:.0f} ns/step, NumPy {np_ns:.0f} ns/step, worst diff {worst:.1e}")
    rows.append(("observer", f"roadmu VehicleObserver::step, 4 corners ({len(meas):,} steps, "
                 f"examples/observer_steps.rs)", reps,
                 f"{1e9 / ns:,.0f} steps/s; {ns:.0f} ns/step = {ns / 4:.0f} ns per corner-step",
                 "1", "≤ 150 ns per corner-step"))
    rows.append(("observer", f"NumPy reference, same equations, vectorised over 4 corners "
                 f"({steps:,} steps; max abs diff {worst:.1e} of RMS)", len(np_times),
                 f"{1e9 / np_ns:,.0f} steps/s; {np_ns / 1e3:.0f} µs/step",
                 f"{np_ns / ns:.0f}x slower", "≥ 300x NumPy"))
    return ns, np_ns, worst


# ---------------------------------------------------------------------------------------------
# 3. replay of one hour
# ---------------------------------------------------------------------------------------------

def bench_replay(args, rows, tmp):
    seconds = 300 if args.quick else 3600
    scen = os.path.join(tmp, "hour.toml")
    with open(os.path.join(REPO, "config/scenarios/motorway_class_a.toml")) as f:
        text = re.sub(r"(?m)^duration_s = .*$", f"duration_s = {seconds}.0", f.read())
    with open(scen, "w") as f:
        f.write(text)
    out = os.path.join(tmp, "hour")
    if args.replay_log:
        busl = args.replay_log
        with open(busl, "rb") as f:
            first = float(f.readline().split(b")")[0][1:])
            f.seek(max(0, os.path.getsize(busl) - 4096))
            last = float(f.read().strip().split(b"\n")[-1].split(b")")[0][1:])
        seconds = round(last - first)
        log(f"replay: using {busl} ({seconds} s of driving; not simulated again)")
    else:
        log(f"replay: simulating {seconds} s of 4-corner driving ...")
        t0 = time.perf_counter()
        sh([ROADMU, "-q", "simulate", "--scenario", scen, "--out", out])
        os.remove(os.path.join(out, "truth.csv"))
        log(f"replay: simulated in {time.perf_counter() - t0:.0f} s")
        busl = os.path.join(out, "bus.log")
    frames = sum(1 for _ in open(busl, "rb"))
    est = os.path.join(tmp, "hour_est.csv")
    runs = []
    for _ in range(1 if args.quick else 3):
        # A fresh est.csv each run (as `hyperfine --prepare 'rm -f est.csv'`): truncating the
        # previous run's 2 GB file would be timed as part of this one.
        if os.path.exists(est):
            os.remove(est)
        runs.append(timed([ROADMU, "-q", "replay", busl, "--out", est]))
    wall, cpu = med(r[0] for r in runs), med(r[1] for r in runs)
    rss = max(r[2] for r in runs)
    rows.append(("replay", f"`roadmu replay` of {seconds} s, 4 corners, 1 kHz inputs "
                 f"({frames:,} frames, est.csv written)", len(runs),
                 f"{wall:.1f} s wall, {cpu:.1f} s CPU = {seconds / wall:,.0f}x real time; "
                 f"RSS {rss / 1024:.0f} MB", "", "≤ 2 s for 1 h"))
    if not args.replay_log:
        shutil.rmtree(out)
    os.remove(est)
    return wall, cpu


# ---------------------------------------------------------------------------------------------
# 4. the daemon
# ---------------------------------------------------------------------------------------------

def idle_ratio(r):
    """The daemon's CPU over the idle VM's. /proc/stat counts whole jiffies (1/100 s), so an
    idle window with no busy jiffy only bounds the idle CPU from above: the ratio is then a
    lower bound, printed as such instead of a division by zero."""
    resolution_pct = 100.0 / os.sysconf("SC_CLK_TCK") / r["idle_s"]
    if r["idle_cpu_pct"] < resolution_pct:
        return (f"≥ {r['roadmu_cpu_pct'] / resolution_pct:.0f}x idle VM CPU (idle below one "
                f"jiffy, {resolution_pct:.2f} %)")
    return f"{r['roadmu_cpu_pct'] / r['idle_cpu_pct']:.0f}x idle VM CPU"


def bench_daemon(args, rows, tmp):
    secs = 10 if args.quick else 30
    runs = [timed([ROADMU, "-q", "run", "--sim", "--realtime", "--duration", str(secs)])
            for _ in range(1 if args.quick else 3)]
    wall, cpu, rss = med(r[0] for r in runs), med(r[1] for r in runs), max(r[2] for r in runs)
    rows.append(("daemon", f"`roadmu run --sim --realtime --duration {secs}` natively (in-process "
                 "plant + observer, 4 corners x 1 kHz)", len(runs),
                 f"{100 * cpu / wall:.2f} % of a core; RSS {rss / 1024:.1f} MB", "",
                 "≤ 1 % of a core, ≤ 10 MB"))
    # The VM sees the repository (not the host's /tmp): the input log and the result go there.
    work = os.path.join(REPO, "target", "bench-daemon")
    os.makedirs(work, exist_ok=True)
    sh([ROADMU, "-q", "simulate", "--scenario",
        "config/scenarios/scenario2_speed_dry_to_snow.toml", "--out", work])
    res = os.path.join(work, "daemon_vcan.json")
    if os.path.exists(res):
        os.remove(res)
    cmd = [os.path.join(REPO, "tests/vcan/with-vcan.sh"), "python3",
           os.path.join(REPO, "benches/daemon_vcan.py"), "--json", res,
           "--log", os.path.join(work, "bus.log"),
           "--seconds", str(10 if args.quick else 20)]
    log("daemon: " + " ".join(cmd))
    p = subprocess.run(cmd, cwd=REPO, text=True, capture_output=True, timeout=1800)
    if p.returncode != 0 or not os.path.exists(res):
        log(p.stdout[-3000:], p.stderr[-3000:])
        rows.append(("daemon", "vcan run", 0, f"failed (exit {p.returncode})", "", ""))
        return None
    r = json.load(open(res))
    env = "QEMU TCG VM" if r["in_vm"] else "native vcan"
    rows.append(("daemon", f"idle {env}: CPU of the whole system, {r['idle_s']} s", 1,
                 f"{r['idle_cpu_pct']:.2f} % of a core", "", ""))
    rows.append(("daemon", f"`roadmu run --config` on vcan0 ({env}), {r['input_hz']:,.0f} "
                 f"input frames/s (4 corners x 1 kHz), {r['seconds']} s", 1,
                 f"{r['roadmu_cpu_pct']:.2f} % of a core; RSS {r['roadmu_rss_kb'] / 1024:.1f} MB"
                 f"; {r['outputs']} estimate frames",
                 idle_ratio(r) if r["in_vm"] else "", "≤ 1 % natively, ≤ 10 MB"))
    rows.append(("daemon", f"frame-in -> estimate-out latency ({env}, {r['latency_n']} samples)",
                 1, f"p50 {r['latency_p50_us']:.0f} µs, p99 {r['latency_p99_us']:.0f} µs",
                 f"{r['latency_p50_us'] / r['echo_p50_us']:.2f}x / "
                 f"{r['latency_p99_us'] / r['echo_p99_us']:.2f}x echo",
                 "within 2x of bare vcan round trip"))
    rows.append(("daemon", f"python-can echo round trip, bare vcan ({env}, {r['echo_n']} trips)",
                 1, f"p50 {r['echo_p50_us']:.0f} µs, p99 {r['echo_p99_us']:.0f} µs", "1", ""))
    return r


# ---------------------------------------------------------------------------------------------
# criterion
# ---------------------------------------------------------------------------------------------

def bench_criterion(args, rows):
    meas = "1" if args.quick else "3"
    for bench in ("codec", "observer", "plant", "roughness", "daemon", "replay"):
        if not os.path.exists(os.path.join(REPO, "benches", f"{bench}.rs")):
            continue
        p = subprocess.run(["cargo", "bench", "--bench", bench, "--", "--measurement-time", meas,
                            "--warm-up-time", "1", "--noplot"], cwd=REPO, text=True,
                           capture_output=True)
        if p.returncode != 0:
            rows.append(("criterion", bench, 0, "failed: " + p.stderr[-200:], "", ""))
            continue
        # "name   time:   [low median high]"
        for m in re.finditer(r"(?m)^(\S[^\n]*?)\s*\n?\s+time:\s+\[(\S+ \S+) (\S+ \S+) (\S+ \S+)\]",
                             p.stdout):
            rows.append(("criterion", f"{bench}: {m.group(1).strip()}", 1,
                         f"{m.group(3)} (median; [{m.group(2)}, {m.group(4)}])", "", ""))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller inputs, fewer repeats")
    ap.add_argument("--repeats", type=int, default=5, help="runs of the fast tools (median)")
    ap.add_argument("--only", default="decode,observer,replay,daemon,criterion")
    ap.add_argument("--no-build", action="store_true", help="use the existing release binaries")
    ap.add_argument("--replay-log", help="replay this bus.log (e.g. a kept 1 h simulation of "
                    "motorway_class_a) instead of simulating one (~10 min)")
    args = ap.parse_args()
    only = set(args.only.split(","))
    if not args.no_build:
        log("building release binaries ...")
        subprocess.run(["cargo", "build", "--release", "--bin", "roadmu", "--example",
                        "observer_steps"], cwd=REPO, check=True)
    info = machine()
    rows = []
    with tempfile.TemporaryDirectory(prefix="roadmu-compare-") as tmp:
        if "decode" in only:
            bench_decode(args, rows)
        if "observer" in only:
            bench_observer(args, rows, tmp)
        if "replay" in only:
            bench_replay(args, rows, tmp)
        if "daemon" in only:
            bench_daemon(args, rows, tmp)
        if "criterion" in only:
            bench_criterion(args, rows)
    info["uptime_end"] = sh(["uptime"]).stdout.strip()
    cmd = "python3 benches/compare.py " + " ".join(sys.argv[1:])
    print(f"- machine: {info['nproc']} cores, {info['cpu']}")
    print(f"- date: {info['date']}, commit {info['commit']}")
    print(f"- load: start `{info['uptime']}`; end `{info['uptime_end']}`")
    print(f"- command: `{cmd.strip()}`\n")
    print("| section | what | runs | median | ratio to roadmu | target |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(str(x) for x in r) + " |")


if __name__ == "__main__":
    main()
