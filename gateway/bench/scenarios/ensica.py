"""ensica-balanced and ensica-underbalanced: the default machine's front axis (Amara & Bordeneuve-Guibé's drive
on a spring-balanced rod-crank), a motion cue with reversals and mid-stroke torque reversals.

Balanced, the shaft torque the load needs changes sign with the acceleration, so the gear
crosses its play mid-stroke; every position controller is compared there. Under-balanced by
30 % (Amara & Bordeneuve-Guibé's stop-gap) the torque never changes sign: PID alone does not cross the gap, and
the bench shows what that costs in motor torque (heat ∝ ∫Tm² dt).
"""

from __future__ import annotations

import dataclasses

from gateway.bench.compare import compare, metric
from gateway.bench.plots import plot_runs
from gateway.bench.scenario import ScenarioRefused, scenario
from gateway.bench.variants import BENCH_PROFILE, only_axis, preset, with_balance
from gateway.protocol.profiles import PROFILES, profile as drive_profile

DURATION = 10.0
START = 2.0  # after the fade-in
AXIS = "front"
COMPENSATORS = ("linuxcnc", "fuzzy_inverse", "fuzzy_inverse_motor", "torque_inverse_cue", "torque_inverse",
                "torque_inverse_motor")


MOTOR_SIDE_GAIN = 0.3  # per crossing: one measurement per gap crossing, not per sample


def with_sensor(controller, sensor: str):
    """The adaptive inverse learning from this sensor (the motor side takes a larger step per crossing).
    The load encoder on a bench profile that has none (`--profile odrive`) refuses the scenario."""
    profile = BENCH_PROFILE.get()
    if sensor == "load" and profile is not None and not drive_profile(profile).load_encoder:
        raise ScenarioRefused(f"this scenario's {controller.type} learns the play from the load encoder, which "
                              f"drives on the {profile} profile do not have (the profiles with one: "
                              + ", ".join(p for p in PROFILES if drive_profile(p).load_encoder) + ")")
    changes = {"sensor": sensor}
    if sensor == "motor":
        changes["gain"] = MOTOR_SIDE_GAIN
    return dataclasses.replace(controller, adaptation=dataclasses.replace(controller.adaptation, **changes))


def position_controllers(cfg) -> dict:
    lib = cfg.controllers
    return {"pid": lib["pid"], "linuxcnc": lib["linuxcnc"],
            "fuzzy_inverse": with_sensor(lib["fuzzy_inverse"], "load"),
            "fuzzy_inverse_motor": with_sensor(lib["fuzzy_inverse"], "motor"),
            "torque_inverse_cue": with_sensor(lib["torque_inverse_cue"], "load"),
            "torque_inverse": with_sensor(lib["torque_inverse"], "load"),
            "torque_inverse_motor": with_sensor(lib["torque_inverse"], "motor")}


def balanced_axis():
    return only_axis(preset("motion-base-3dof"), AXIS)


def _balanced(progress) -> dict:
    cfg = balanced_axis()
    runs, traces = compare(cfg, AXIS, position_controllers(cfg), DURATION, start=START, progress=progress)
    pid_shock, pid_torque = metric(runs, "pid", "shock_peak"), metric(runs, "pid", "torque_rms")
    table = {}
    for name in COMPENSATORS:
        table[name] = {"rms_error_ratio": metric(runs, name, "rms_error_ratio"),
                       "shock_over_pid": metric(runs, name, "shock_peak") / pid_shock,
                       "torque_rms_over_pid": metric(runs, name, "torque_rms") / pid_torque}
    best = min(table, key=lambda n: table[n]["shock_over_pid"])
    g = table[best]
    return {
        "scenario": "ensica-balanced",
        "description": __doc__.strip().splitlines()[0],
        "runs": runs,
        "against_pid": table,
        "best": best,
        "goals": {"rms_error_ratio_le_1.2": g["rms_error_ratio"] <= 1.2,
                  "shock_le_0.2_of_pid": g["shock_over_pid"] <= 0.2,
                  "torque_rms_within_2pct_of_pid": abs(g["torque_rms_over_pid"] - 1.0) <= 0.02},
        "_traces": traces,
    }


def _underbalanced(progress) -> dict:
    balanced = balanced_axis()
    cfg = with_balance(balanced, 0.7)
    runs, traces = compare(cfg, AXIS, {"pid": cfg.controllers["pid"]}, DURATION, start=START, progress=progress,
                           extra={"balance": 0.7})
    progress("reference: PID on the balanced axis")
    ref_runs, ref_traces = compare(balanced, AXIS, {"pid_balanced": balanced.controllers["pid"]}, DURATION,
                                   start=START, extra={"balance": 1.0})
    runs += ref_runs
    traces.update(ref_traces)
    under, bal = metric(runs, "pid", "torque_rms"), metric(runs, "pid_balanced", "torque_rms")
    return {
        "scenario": "ensica-underbalanced",
        "description": "Amara & Bordeneuve-Guibé's stop-gap: 30 % under-balance, PID only; what it costs in torque",
        "runs": runs,
        "torque_rms_over_balanced": under / bal,
        "heat_over_balanced": (under / bal) ** 2,
        "_traces": traces,
    }


def _plot_balanced(result: dict, path: str) -> None:
    plot_runs(result, path, title="ensica-balanced: load error, gap, torque and play estimates",
              window=(START, START + 3.0))


def _plot_underbalanced(result: dict, path: str) -> None:
    plot_runs(result, path, title="ensica-underbalanced: PID, 30 % under-balanced vs balanced",
              window=(START, START + 3.0))


scenario("ensica-balanced", "Amara & Bordeneuve-Guibé's axis, spring-balanced: every position compensator against PID",
         _plot_balanced)(_balanced)
scenario("ensica-underbalanced", "Amara & Bordeneuve-Guibé's stop-gap, 30 % under-balance: PID, the shock and heat reference",
         _plot_underbalanced)(_underbalanced)
