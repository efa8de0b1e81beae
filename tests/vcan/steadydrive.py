"""A steady drive on a flat road as a candump -L log, for the cases that need live inputs but not
the simulator's dynamics (timeouts, corrupted frames, interface loss, flood, cycle times).

Every force in balance at 20 m/s, as in the daemon's own integration test (tests/it/daemon_runtime.rs):
no suspension motion, wheels at v/r, wheel torque r·Cr·(ms+mu)·g (rolling resistance only),
engine at the gear ratio times the wheel speed with the four wheels' torque over the ratio. The
parameters come from config/roadmu.toml's [vehicle]; the frames are encoded with cantools from
dbc/roadmu.dbc, counter and CRC per E2E P01. Truth is trivial: ζ = 0, μ = Cr, in every corner.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import e2e_p01
from prepare import REPO

SPEED_M_S = 20.0
CYCLE_S = 0.001  # GenMsgCycleTime of every input message in dbc/roadmu.dbc
T0 = 1_700_000_000.0


def vehicle() -> dict:
    return tomllib.loads((REPO / "config" / "roadmu.toml").read_text())["vehicle"]


def rolling_resistance() -> float:
    """μ of every corner in this drive: Fx = Cr·Fn balances rolling resistance."""
    return float(vehicle()["rolling_resistance"])


def static_load_n() -> float:
    """(ms + mu)·g of one corner, N."""
    v = vehicle()
    return (v["sprung_mass_kg"] + v["unsprung_mass_kg"]) * v["gravity_m_s2"]


def signal_values() -> dict[str, float]:
    """Every input signal of the DBC at the steady state (CRC and counter signals excluded)."""
    v = vehicle()
    load_n = static_load_n()
    wheel_rad_s = SPEED_M_S / v["wheel_radius_m"]
    wheel_torque = v["wheel_radius_m"] * v["rolling_resistance"] * load_n
    values = {"VehicleSpeed": SPEED_M_S, "EngineSpeed": wheel_rad_s * v["gear_ratio"],
              "EngineTorque": 4 * wheel_torque / v["gear_ratio"], "GearRatio": v["gear_ratio"]}
    for c in ("FL", "FR", "RL", "RR"):
        values |= {f"SprungDisp_{c}": 0.0, f"SprungVel_{c}": 0.0, f"UnsprungVel_{c}": 0.0,
                   f"SprungAccel_{c}": 0.0, f"UnsprungAccel_{c}": 0.0, f"ActuatorForce_{c}": 0.0,
                   f"WheelSpeed_{c}": wheel_rad_s, f"WheelTorque_{c}": wheel_torque}
    return values


def write(path: Path, seconds: float, iface: str = "vcan0") -> int:
    """Write `seconds` of the drive (every input message each millisecond); returns the count."""
    import cantools

    db = cantools.database.load_file(str(REPO / "dbc" / "roadmu.dbc"))
    values = signal_values()
    # Payloads differ only in counter and CRC: encode each message once, then its 15 variants.
    variants = []
    for msg in sorted((m for m in db.messages if "ROADMU" not in m.senders), key=lambda m: m.frame_id):
        data = {s.name: values.get(s.name, 0.0) for s in msg.signals}
        base = msg.encode(data, scaling=True, strict=True)
        variants.append([(msg.frame_id, e2e_p01.with_crc(e2e_p01.with_counter(base, k), e2e_p01.AUTOSAR,
                                                          msg.frame_id).hex().upper())
                         for k in range(e2e_p01.COUNTER_MODULUS)])
    lines = []
    for k in range(int(round(seconds / CYCLE_S))):
        t = f"({T0 + k * CYCLE_S:.6f}) {iface} "
        for per_msg in variants:
            ident, hexdata = per_msg[k % e2e_p01.COUNTER_MODULUS]
            lines.append(f"{t}{ident:03X}#{hexdata}\n")
    path.write_text("".join(lines))
    return len(lines)
