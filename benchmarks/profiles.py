"""The default machine on each drive profile side by side: tracking, shock, loop delay, bus load.

    python benchmarks/profiles.py [--seconds 10]

Each preset runs in lock-step with the built-in emulator. Loop delay: from the moment a drive
sampled the feedback a command was computed from to the moment that command reached the
drive's torque loop (the drive's own dead time excluded), median and worst. Tracking: the rms
of load (or, without a load encoder, motor) position against the reference after 2 s. The
native machine without its load encoder stands beside the ODrive one, which has none. Shock:
the fastest closing speed of the gear's play at a contact (the impact the pilot feels), and the
contacts per second, over the scored span, on the front axis. Figures only; nothing here
asserts a time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from emulator.drive import DriveModel  # noqa: E402
from gateway.config import parse_config, load_preset  # noqa: E402
from gateway.fieldbus.bus_load import bus_load  # noqa: E402
from harness import Machine  # noqa: E402


def no_load_encoder():
    import tomllib

    from gateway.resources import preset_path

    doc = tomllib.loads(preset_path("motion-base-3dof").read_text())
    doc["axis_defaults"]["encoder"]["load_counts_per_rev"] = 0
    doc["name"] = "motion-base-3dof, no load encoder"
    return parse_config(doc)


def measure(cfg, seconds: float) -> dict:
    sampled: dict[int, float] = {}
    delays: list[float] = []
    feedback, command = DriveModel.feedback, DriveModel.command_torque

    def timed_feedback(self, t):
        sampled[self.node] = t
        return feedback(self, t)

    def timed_command(self, t, torque):
        if self.node in sampled:
            delays.append(t - sampled[self.node])
        return command(self, t, torque)

    DriveModel.feedback, DriveModel.command_torque = timed_feedback, timed_command
    try:
        m = Machine(cfg)
        m.gateway.enable(0.0)
        m.run(2.0)
        for a in m.gateway.axes.values():
            a.stats.error_sq_sum, a.stats.error_samples = 0.0, 0
        delays.clear()
        plant = m.emulator.by_name["front"].plant
        plant.contacts.clear()
        m.run(2.0 + seconds)
        contacts = [v for tc, v in plant.contacts if tc >= 2.0]
    finally:
        DriveModel.feedback, DriveModel.command_torque = feedback, command
    return {"rms_mrad": {n: a.stats.rms_error * 1e3 for n, a in m.gateway.axes.items()},
            "faults": [a.fault_reason for a in m.gateway.axes.values() if a.fault_reason],
            "delay_median_ms": statistics.median(delays) * 1e3, "delay_max_ms": max(delays) * 1e3,
            "closing_max": max(contacts, default=0.0), "contacts_per_s": len(contacts) / seconds,
            "bus_load": bus_load(cfg).worst}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds scored per profile")
    args = ap.parse_args()
    machines = [("native", load_preset("motion-base-3dof")), ("cia402", load_preset("motion-base-3dof-cia402")),
                ("native, no load encoder", no_load_encoder()), ("odrive", load_preset("motion-base-3dof-odrive"))]
    print(f"{'profile':24s} {'rms front / rear_left / rear_right, mrad':42s} {'front impact rad/s, /s':23s} "
          f"{'loop delay median / max, ms':28s} bus load")
    for label, cfg in machines:
        r = measure(cfg, args.seconds)
        rms = " / ".join(f"{v:.3f}" for v in r["rms_mrad"].values())
        print(f"{label:24s} {rms:42s} {r['closing_max']:8.4f}, {r['contacts_per_s']:5.1f}{'':8s} "
              f"{r['delay_median_ms']:6.2f} / {r['delay_max_ms']:5.2f}{'':15s} "
              f"{r['bus_load'] * 100:5.1f} %" + (f"  faults: {r['faults']}" if r["faults"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
