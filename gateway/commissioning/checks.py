"""What a CiA 402 drive's answers mean for a machine: the checks of commissioning. No I/O.

The runner (gateway.runners.commissioning) reads the objects; this judges them against the
axis' configuration and the drive's object dictionary (its EDS, parsed by canopen).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import canopen

from gateway.commissioning.objects import CST_BIT, mapping_for
from gateway.config import AxisConfig


class CommissioningError(RuntimeError):
    """A drive that cannot be used as configured, with the reason."""


def default_eds() -> str:
    from emulator.cia402_drive import EMULATED_EDS

    return str(EMULATED_EDS)


def eds_of(ax: AxisConfig) -> str:
    return ax.drive.eds or default_eds()


def load_eds(name: str, ax: AxisConfig):
    try:
        return canopen.import_od(eds_of(ax), ax.node)
    except FileNotFoundError:
        raise CommissioningError(f"axis {name}: no EDS file {eds_of(ax)}") from None
    except Exception as exc:  # noqa: BLE001: canopen raises many kinds for a malformed file
        raise CommissioningError(f"axis {name}: the EDS {eds_of(ax)} cannot be read: {exc}") from None


@dataclass
class DriveReport:
    axis: str
    node: int
    identity: dict = field(default_factory=dict)
    facts: dict = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def judge(r: DriveReport, od, ax: AxisConfig) -> None:
    """Fill the report's problems and notes from what the drive said (r.identity, r.facts) and its
    object dictionary, against the axis' configuration."""
    if r.identity["device_type"] & 0xFFFF != 402:
        r.problems.append(f"0x1000 device type 0x{r.identity['device_type']:08X}: not a CiA 402 drive")
    if not r.facts["supported_modes"] & CST_BIT:
        r.problems.append(f"0x6502 supported drive modes 0x{r.facts['supported_modes']:08X}: bit 9, cyclic "
                          "synchronous torque, is missing")
    for mapping, entries in mapping_for(ax.encoder.has_load_encoder).items():
        bits = 0
        for index, sub, size in entries:
            var = od.get_variable(index, sub)
            if var is None:
                r.problems.append(f"0x{mapping:04X}: the drive has no object 0x{index:04X}.{sub} to map")
                continue
            if not getattr(var, "pdo_mappable", True):
                r.problems.append(f"0x{mapping:04X}: 0x{index:04X}.{sub} cannot be mapped to a PDO")
            if len(var) != size:
                r.problems.append(f"0x{mapping:04X}: 0x{index:04X}.{sub} {var.name} is {len(var)} bits on this drive, "
                                  f"lashgate's frames carry it in {size}")
            bits += len(var)
        if bits > 64:
            r.problems.append(f"0x{mapping:04X}: the mapping needs {bits} bits, over the 64 (8 bytes) of one PDO")
    rated = r.facts["rated_torque_mNm"] * 1e-3 * ax.drive.gear_ratio
    if rated <= 0.0:
        r.problems.append(f"0x6076 motor rated torque is {r.facts['rated_torque_mNm']} mN·m: the target torque "
                          "0x6071 is in per mille of it, so no torque lashgate sends would be what it means; "
                          "enter the motor's data in the drive first")
    elif abs(rated - ax.drive.rated_torque) > 0.01 * ax.drive.rated_torque:
        r.problems.append(f"0x6076 rated torque {r.facts['rated_torque_mNm']} mN·m at the motor is "
                          f"{rated:g} N·m at the output through {ax.drive.gear_ratio:g}:1, but drive.rated_torque "
                          f"is {ax.drive.rated_torque:g} N·m: correct one of them")
    else:
        r.notes.append(f"rated torque {ax.drive.rated_torque:g} N·m at the output (0x6076 agrees)")
    if r.facts["encoder_increments"] != ax.encoder.motor_counts_per_rev:
        r.problems.append(f"0x608F.1 encoder increments {r.facts['encoder_increments']}, but "
                          f"encoder.motor_counts_per_rev is {ax.encoder.motor_counts_per_rev}")
