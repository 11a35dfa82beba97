"""The configuration schema. Every quantity is SI and referred to the gearbox output.

Each field carries its unit, bounds and a one-line meaning in its metadata; the loader uses them
for validation and error messages, `lashgate config check` prints them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Optional


# The largest magnitude a configured number may have, whatever its own bounds: no quantity of a
# motion base comes near it in SI units (stiffness, the largest, is 1e5 to 1e8 N·m/rad; a 32-bit
# encoder counts 2^32 a revolution), and beyond it the models built from the numbers overflow (a
# gear ratio of 1e308 makes the motor encoder's quantum at the output 0) instead of refusing.
LARGEST_NUMBER = 1e9
LARGEST_WHOLE_NUMBER = 2**32


def largest_magnitude(hint) -> tuple[float | int, str] | None:
    """(the largest magnitude the loader takes for a number of this type, as the reference and the
    errors write it), or None for a type that is not a number."""
    if hint is float:
        return LARGEST_NUMBER, f"{LARGEST_NUMBER:g}"
    if hint is int:
        return LARGEST_WHOLE_NUMBER, str(LARGEST_WHOLE_NUMBER)
    return None


def q(unit: str, doc: str, *, default=None, ge: float | None = None, gt: float | None = None,
      le: float | None = None, required: bool = False):
    """A configured quantity: unit, meaning and bounds (ge: >=, gt: >, le: <=)."""
    meta = {"unit": unit, "doc": doc, "ge": ge, "gt": gt, "le": le}
    if required:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


def section(cls, doc: str = ""):
    return field(default_factory=cls, metadata={"doc": doc})


@dataclass(frozen=True, kw_only=True)
class BusConfig:
    interface: str = q("", "python-can interface: virtual, socketcan, udp_multicast, ...", default="virtual")
    channel: str = q("", "python-can channel, e.g. can0", default="lashgate")
    bitrate: int = q("bit/s", "nominal bit rate of the bus", default=1_000_000, ge=10_000, le=1_000_000)
    load_limit: float = q("1", "largest worst-case bus load the gateway accepts", default=0.7, gt=0.0, le=1.0)
    sync: Literal["gateway", "kernel"] = q(
        "", "who sends SYNC: the gateway's loop at each deadline, or SocketCAN's broadcast manager in the "
        "kernel (socketcan; native or CiA 402 drives), the gateway's cycle then following each SYNC it sees",
        default="gateway")

    @property
    def echoes_own_frames(self) -> bool:
        """The transport loops every frame back to its sender: udp_multicast does; python-can's
        virtual bus and SocketCAN, as lashgate opens them, do not (SocketCAN's own-message
        reception is off)."""
        return self.interface == "udp_multicast"


@dataclass(frozen=True, kw_only=True)
class ShaftConfig:
    model: Literal["dead_zone", "physical", "elasto_backlash"] = q(
        "", "shaft model (docs/algorithms.md §1)", default="physical")
    stiffness: float = q("N·m/rad", "gear and shaft torsional stiffness ks", required=True, gt=0.0)
    damping: float = q("N·m·s/rad", "inner shaft damping cs", default=0.0, ge=0.0)
    backlash: float = q("rad", "total play 2α (0.25° = 4.3633e-3 rad)", default=0.0, ge=0.0, le=0.5)


@dataclass(frozen=True, kw_only=True)
class BrakeConfig:
    """The motor's holding brake: engages when the drive's power stage goes off (Disable, a
    fault, STO) after engage_delay, releases on enable, and slips above its holding torque."""

    holding_torque: float = q("N·m", "holding torque, referred to the output (0: no brake)", default=0.0, ge=0.0)
    engage_delay: float = q("s", "from power off to the brake holding", default=0.05, ge=0.0, le=2.0)


@dataclass(frozen=True, kw_only=True)
class EndStopConfig:
    """Mechanical end stops at the crank's limits: a stiff, damped contact on the load angle
    that only pushes. Absent limits: no stop on that side."""

    min: Optional[float] = q("rad", "load angle of the lower stop (absent: none)", default=None)
    max: Optional[float] = q("rad", "load angle of the upper stop (absent: none)", default=None)
    stiffness: float = q("N·m/rad", "contact stiffness", default=1.0e6, gt=0.0)
    damping: float = q("N·m·s/rad", "contact damping", default=4000.0, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class PlantConfig:
    motor_inertia: float = q("kg·m²", "motor and gear input inertia Jm, referred to the output", required=True, gt=0.0)
    load_inertia: float = q("kg·m²", "load inertia Jl", required=True, gt=0.0)
    motor_viscous: float = q("N·m·s/rad", "motor viscous friction cm", default=0.0, ge=0.0)
    load_viscous: float = q("N·m·s/rad", "load viscous friction cl", default=0.0, ge=0.0)
    motor_coulomb: float = q("N·m", "motor Coulomb friction", default=0.0, ge=0.0)
    load_coulomb: float = q("N·m", "load Coulomb friction", default=0.0, ge=0.0)
    shaft: ShaftConfig = field(metadata={"doc": "the shaft between the masses"})
    brake: BrakeConfig = section(BrakeConfig, "the motor's holding brake")
    end_stops: EndStopConfig = section(EndStopConfig, "mechanical end stops of the load")


@dataclass(frozen=True, kw_only=True)
class DriveConfig:
    profile: str = q("", "the protocol the drive speaks: native, cia402 or odrive",
                     default="native")
    feedback_rate: float = q("Hz", "odrive: the rate it sends encoder estimates at (its cyclic message rate; "
                                    "0: the cycle rate)", default=0.0, ge=0.0, le=10000.0)
    torques_rate: float = q("Hz", "odrive: the rate it sends Get_Torques at (can.torques_msg_rate_ms); the "
                                   "gateway checks by it that the torque it commands is the torque the drive "
                                   "follows", default=100.0, gt=0.0, le=10000.0)
    eds: Optional[str] = q("", "cia402: the drive's EDS or DCF file (absent: the emulated drive's, shipped with "
                               "lashgate); a relative path is from the working directory", default=None)
    gear_ratio: float = q("1", "motor revolutions per output revolution", default=1.0, gt=0.0)
    rated_torque: float = q("N·m", "rated output torque; the wire torque is in per mille of it", required=True, gt=0.0)
    peak_torque: float = q("N·m", "largest output torque the drive delivers", required=True, gt=0.0)
    delay: float = q("s", "torque loop dead time td", default=0.0, ge=0.0, le=0.1)
    lag: float = q("s", "torque loop time constant te", default=0.0, ge=0.0, le=0.1)
    command_timeout: float = q("s", "drive watchdog: zero torque and fault without commands for this long",
                               default=0.05, gt=0.0, le=10.0)
    velocity_filter: float = q("s", "time constant of the drive's velocity estimate", default=0.001, ge=0.0, le=1.0)
    heartbeat_period: float = q("s", "NMT heartbeat period", default=0.1, gt=0.0, le=60.0)

    def feedback_period(self, cycle: float) -> float:
        """The interval between two of the drive's feedbacks when nothing is late: its own
        feedback_rate's (odrive), else the cycle's."""
        return 1.0 / self.feedback_rate if self.feedback_rate else cycle


@dataclass(frozen=True, kw_only=True)
class EncoderConfig:
    motor_counts_per_rev: int = q("counts", "motor encoder counts per motor revolution", default=4096, ge=4)
    load_counts_per_rev: int = q("counts", "load encoder counts per output revolution (0: none)", default=0, ge=0)

    @property
    def has_load_encoder(self) -> bool:
        """Whether the axis has a load encoder: the one place that reads it from the counts."""
        return self.load_counts_per_rev > 0


@dataclass(frozen=True, kw_only=True)
class TorqueStep:
    torque: float = q("N·m", "load disturbance torque Td (positive opposes positive motion)", required=True)
    start: float = q("s", "when it is applied", default=0.0, ge=0.0)
    end: Optional[float] = q("s", "when it is removed (absent: never)", default=None, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class TorqueSine:
    amplitude: float = q("N·m", "amplitude of a sinusoidal load disturbance", required=True)
    frequency: float = q("Hz", "its frequency", required=True, gt=0.0, le=1000.0)
    phase: float = q("rad", "its phase", default=0.0)
    start: float = q("s", "when it starts", default=0.0, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class GravityConfig:
    """Rod-crank cabin weight minus spring balance (Amara & Bordeneuve-Guibé):
    Tg(θ) = W·cos(θ0 + θ) − b·(W·cos θ0 − k·θ), W weight_torque, θ0 crank_offset, b balance, k spring_rate."""

    weight_torque: float = q("N·m", "cabin weight on the crank, m·g·r", default=0.0, ge=0.0)
    crank_offset: float = q("rad", "crank angle from horizontal at mid-stroke", default=0.0, ge=-1.6, le=1.6)
    balance: float = q("1", "spring balance: 1 full, 0.7 the paper's 30 % under-balance", default=1.0, ge=0.0, le=2.0)
    spring_rate: float = q("N·m/rad", "slope of the spring torque with crank angle", default=0.0, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class LoadConfig:
    seat_radius: float = q("m", "the lever from the load angle to the pilot's seat (a rod-crank arm: the crank "
                                "radius); the bench gives shock at the seat as this times the load's angular "
                                "acceleration", default=0.3, gt=0.0, le=10.0)
    gravity: GravityConfig = section(GravityConfig, "weight and spring balance")
    steps: tuple[TorqueStep, ...] = field(default=(), metadata={"doc": "load torque steps"})
    sines: tuple[TorqueSine, ...] = field(default=(), metadata={"doc": "sinusoidal load torques"})


@dataclass(frozen=True, kw_only=True)
class SineComponent:
    amplitude: float = q("rad", "amplitude (rad/s for a speed cue)", required=True)
    frequency: float = q("Hz", "frequency", required=True, gt=0.0, le=50.0)
    phase: float = q("rad", "phase", default=0.0)


@dataclass(frozen=True, kw_only=True)
class CueConfig:
    """The built-in motion cue: offset plus a sum of sines, faded in smoothly."""

    kind: Literal["position", "speed"] = q("", "what the cue commands", default="position")
    offset: float = q("rad", "constant part (rad/s for a speed cue)", default=0.0)
    fade_in: float = q("s", "raised-cosine fade-in of the sines", default=1.0, ge=0.0)
    sines: tuple[SineComponent, ...] = field(default=(), metadata={"doc": "sine components"})


@dataclass(frozen=True, kw_only=True)
class PidConfig:
    """PID on motor position (referred to the output) with velocity and acceleration feed-forward."""

    type: Literal["pid"] = "pid"
    kp: float = q("N·m/rad", "proportional gain", required=True, ge=0.0)
    ki: float = q("N·m/(rad·s)", "integral gain", default=0.0, ge=0.0)
    kd: float = q("N·m·s/rad", "derivative gain on the speed error", default=0.0, ge=0.0)
    velocity_ff: float = q("N·m·s/rad", "velocity feed-forward (viscous friction)", default=0.0, ge=0.0)
    acceleration_ff: float = q("kg·m²", "acceleration feed-forward (total inertia)", default=0.0, ge=0.0)
    integral_limit: float = q("N·m", "largest integral contribution", default=1e9, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class PiSpeedConfig:
    """PI on motor speed, kp·(Ti·s + 1)/(Ti·s), as the TU/e report's speed loops."""

    type: Literal["pi_speed"] = "pi_speed"
    kp: float = q("N·m·s/rad", "proportional gain", required=True, ge=0.0)
    ti: float = q("s", "integral time", required=True, gt=0.0)
    integral_limit: float = q("N·m", "largest integral contribution", default=1e9, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class PiObserverConfig:
    """TU/e report §2.1 "strong action": PI on motor speed plus K0 times the filtered shaft-torque
    estimate T̂ = (Tm − Jm·s·ωm)/(tfilt·s + 1)."""

    type: Literal["pi_observer"] = "pi_observer"
    kp: float = q("N·m·s/rad", "proportional gain", required=True, ge=0.0)
    ti: float = q("s", "integral time", required=True, gt=0.0)
    integral_limit: float = q("N·m", "largest integral contribution", default=1e9, ge=0.0)
    observer_gain: float = q("1", "K0, the share of the shaft-torque estimate added to the PI output",
                             required=True, ge=-10.0, le=10.0)
    filter_time: float = q("s", "tfilt, time constant of the estimate and of the compensation", required=True, gt=0.0)
    motor_inertia: float = q("kg·m²", "Ĵm, the motor inertia the observer assumes", required=True, gt=0.0)


@dataclass(frozen=True, kw_only=True)
class SpeedFilterConfig:
    """TU/e report eq. 2.9: kp·(Ti·s+1)/(Ti·s) · (s²/ω1²+2ζ1·s/ω1+1)/(s²/ω2²+2ζ2·s/ω2+1)
    · (s²/ω3²+2ζ3·s/ω3+1)/(s²/ω4²+2ζ4·s/ω4+1) on the motor speed error, Tustin at the loop rate."""

    type: Literal["speed_filter"] = "speed_filter"
    kp: float = q("N·m·s/rad", "proportional gain", required=True, ge=0.0)
    ti: float = q("s", "integral time", required=True, gt=0.0)
    omega: tuple[float, ...] = field(default=(), metadata={
        "unit": "rad/s", "doc": "ω1, ω2, ω3, ω4: corner frequencies of the two filters (numerator, denominator)",
        "gt": 0.0, "ge": None, "le": None})
    zeta: tuple[float, ...] = field(default=(), metadata={
        "unit": "1", "doc": "ζ1, ζ2, ζ3, ζ4: their damping ratios", "gt": 0.0, "ge": None, "le": 10.0})
    integral_limit: float = q("N·m", "largest integral contribution", default=1e9, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class SoftSwitchingConfig:
    """TU/e report §3.3 "weak action": u = v·u_high + (1 − v)·u_low, v = clip((|T| − Tmin)/(Tmax − Tmin), 0, 1)
    with T the motor torque."""

    type: Literal["soft_switching"] = "soft_switching"
    high: SpeedFilterConfig = field(metadata={"doc": "G_high, used under load"})
    low: SpeedFilterConfig = field(metadata={"doc": "G_low, used near zero torque"})
    torque_min: float = q("N·m", "Tmin: at or below it only G_low acts", default=0.0, ge=0.0)
    torque_max: float = q("N·m", "Tmax: at or above it only G_high acts (TU/e report: ks·α)", required=True, gt=0.0)
    integral: Literal["shared", "separate"] = q(
        "", "shared: one integral of the blended gain feeds both controllers, so no state is left free while one "
        "is idle (settles from any initial state); separate: each its own (the TU/e report's literal blend, whose "
        "idle integral decides which attractor the loop reaches)", default="shared")
    tracking_time: float = q("s", "integral = separate: each controller's integral follows the applied torque, in "
                             "proportion to how little it is used, with this time constant (0: independent states)",
                             default=0.0, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class PlayAdaptationConfig:
    """On-line estimate of the play d̂± (docs/algorithms.md §2): gradient steps with projection, leakage
    toward the configured play and a dead band, from the load encoder or from the motor side."""

    sensor: Literal["auto", "load", "motor", "none"] = q(
        "", "error source: load encoder, motor side (gap crossings through the torque estimate; "
        "experimental: up to 154 % off on the identify bench), auto (load with a load encoder, else none), "
        "none (the configured play, fixed)", default="auto")
    error: Literal["model", "fit", "tracking"] = q(
        "", "load sensor only: model (twist − d̂ − T̂/ks, the backlash model's output error), fit (a robust "
        "fit of the twist on both flanks against the load-side torque, which learns the stiffness with the "
        "play and does not use the motor inertia) or tracking (yd − y, Amara & Bordeneuve-Guibé's literal "
        "law, which also learns the loop's lag)", default="fit")
    gain: float = q("1", "Kb: share of the error taken per sample (load) or per crossing (motor)",
                    default=0.02, ge=0.0, le=1.0)
    max_play: float = q("rad", "projection: the estimate of the total play stays in [0, max_play]",
                        default=0.02, gt=0.0, le=0.5)
    leakage: float = q("1/s", "pull of the estimate toward the configured play (guards against drift)",
                       default=0.0, ge=0.0)
    dead_band: float = q("rad", "errors smaller than this do not adapt (noise)", default=0.0, ge=0.0)
    torque_threshold: float = q("N·m", "|T̂| above which the gear is taken to be in contact on T̂'s side",
                                default=20.0, gt=0.0)
    filter_time: float = q("s", "time constant of the shaft-torque estimate (and of the measured twist it is "
                           "compared with); Ĵm·ω̇m from the drive's speed is noisy, ~26 N·m RMS unfiltered at "
                           "500 Hz on the default machine", default=0.03, gt=0.0)
    fit_threshold: float = q("N·m", "fit error: |load-side torque| above which a sample is on a flank",
                             default=10.0, gt=0.0)
    fit_relative_threshold: float = q(
        "1", "fit error: the fit also leaves out samples under this share of the window's rms load-side torque "
        "(strong motions ring through the filter near zero torque)", default=0.5, ge=0.0, le=2.0)
    fit_filter_time: float = q("s", "fit error: time constant of the double filter on the load encoder",
                               default=0.01, gt=0.0)
    fit_min_samples: int = q("1", "fit error: samples on each flank before the fit replaces the "
                             "configured play", default=30, ge=3)
    memory: float = q("s", "fit error: the fit uses the last memory × cycle rate samples on a flank (the "
                      "last `memory` s of contact)", default=20.0, gt=0.0, le=120.0)
    contact_time: float = q("s", "motor side: a contact on the new flank counts once it has lasted this long",
                            default=0.01, ge=0.0, le=1.0)


@dataclass(frozen=True, kw_only=True)
class DriveModelConfig:
    """What a compensator assumes of the mechanics (may differ from the plant: that is the test)."""

    motor_inertia: float = q("kg·m²", "Ĵm", required=True, gt=0.0)
    load_inertia: float = q("kg·m²", "Ĵl", required=True, gt=0.0)
    stiffness: float = q("N·m/rad", "k̂s", required=True, gt=0.0)
    motor_viscous: float = q("N·m·s/rad", "ĉm", default=0.0, ge=0.0)
    load_viscous: float = q("N·m·s/rad", "ĉl", default=0.0, ge=0.0)
    motor_coulomb: float = q("N·m", "motor Coulomb friction", default=0.0, ge=0.0)
    load_coulomb: float = q("N·m", "load Coulomb friction", default=0.0, ge=0.0)
    coulomb_speed: float = q("rad/s", "speed over which the Coulomb sign is smoothed", default=0.005, gt=0.0)


@dataclass(frozen=True, kw_only=True)
class FuzzyInverseConfig:
    """Amara & Bordeneuve-Guibé: zd = yd + d̂ᵀ·X(ẏd), the basis on the sign of the desired load velocity, in front of a
    PID on motor position."""

    type: Literal["fuzzy_inverse"] = "fuzzy_inverse"
    loop: PidConfig = field(metadata={"doc": "the position loop on the motor-side reference zd"})
    model: DriveModelConfig = field(metadata={"doc": "the mechanics the estimator assumes"})
    play: float = q("rad", "total play 2α assumed at start (the estimate starts here)", required=True, ge=0.0, le=0.5)
    basis: Literal["indicator", "smooth"] = q(
        "", "indicator: the paper's (zd jumps at reversals); smooth: a raised-cosine band in ẏd", default="indicator")
    transition_speed: float = q("rad/s", "smooth basis: half-width of the band in ẏd", default=0.02, gt=0.0)
    adaptation: PlayAdaptationConfig = section(PlayAdaptationConfig, "on-line estimate of the play")


@dataclass(frozen=True, kw_only=True)
class InertiaAdaptationConfig:
    """On-line correction of the feed-forward inertia (docs/algorithms.md, "The feed-forward inertia,
    corrected on line"): a least-squares fit, with a fading memory, of what the position loop adds
    against the reference's acceleration; the correction joins Ĵm + Ĵl in the feed-forward, bounded,
    and only as far as the play compensation is in."""

    enabled: bool = q("", "correct the feed-forward inertia on line", default=False)
    memory: float = q("s", "time constant of the fit's fading memory", default=3.0, gt=0.0, le=60.0)
    bandwidth: float = q("rad/s", "the loop's output and the regressors pass the same second-order low-pass "
                         "of this corner (what the loop adds above it is not inertia)", default=9.42,
                         gt=0.0, le=1000.0)
    max_reduction: float = q("1", "the correction takes at most this share of Ĵm + Ĵl off", default=0.4,
                             ge=0.0, le=0.9)
    max_increase: float = q("1", "the correction adds at most this share of Ĵm + Ĵl (0: it only ever takes "
                            "inertia off: on a fast multisine the loop's lag reads as extra inertia, and "
                            "adding it cost seat shock)", default=0.0, ge=0.0, le=1.0)
    max_friction_reduction: float = q("1", "the fit's friction-sign coefficient, over the model's Coulomb "
                                      "frictions F̂m + F̂l, scales them (in the predicted torque and the "
                                      "feed-forward) down to at most this share less (0: the model's "
                                      "friction stays as it is)", default=0.9, ge=0.0, le=0.95)
    max_friction_increase: float = q("1", "the scale may exceed 1 by at most this (0: it only ever takes "
                                     "friction off: on a plant with three times the friction, feeding "
                                     "it forward cost torque)", default=0.0, ge=0.0, le=5.0)
    min_excitation: float = q("rad/s²", "the fit is not updated until the filtered reference acceleration's "
                              "energy in memory reaches that of this rms over a full memory", default=0.05,
                              ge=0.0)
    update_period: float = q("s", "how often the fit is solved", default=0.05, gt=0.0, le=1.0)


@dataclass(frozen=True, kw_only=True)
class TorqueInverseConfig:
    """Torque-scheduled backlash inverse: the gap side follows the predicted shaft torque
    T̂s = Ĵl·ÿd + ĉl·ẏd + F̂l·sgn(ẏd) + Tg(yd) (+ the static torque learnt);
    zd = yd + d̂·S(T̂s/band) + T̂s/k̂s, S a C¹ step with zero slope at its ends (soft landing),
    evaluated `anticipation` ahead."""

    type: Literal["torque_inverse"] = "torque_inverse"
    loop: PidConfig = field(metadata={"doc": "the position loop on the motor-side reference zd"})
    model: DriveModelConfig = field(metadata={"doc": "the mechanics the inverse and estimator assume"})
    play: float = q("rad", "total play 2α assumed at start", required=True, ge=0.0, le=0.5)
    band: float = q("N·m", "half-width in predicted shaft torque over which the gap is crossed", default=5.0, gt=0.0)
    hysteresis: float = q("N·m", "the flank the gear rests on is kept until the predicted torque is this far "
                          "past zero the other way (0: the crossing is centred on zero)", default=0.0, ge=0.0)
    weak_torque: float = q("N·m", "where the predicted torque's swings (their envelope, decaying over "
                           "fade_time) stay below this, the compensation fades out, fully at half of it: "
                           "crossing the play for torque reversals this weak costs the motor's inertia more "
                           "torque and shock than it saves (0: never fades)", default=0.0, ge=0.0)
    fade_time: float = q("s", "how long a torque swing holds the compensation in, and the time constant of its "
                         "fading", default=1.0, gt=0.0, le=60.0)
    max_torque_frequency: float = q("rad/s", "where the predicted torque's characteristic frequency (rms of its "
                                    "rate over rms of its swing, averaged over fade_time, below a low-pass at "
                                    "2.5 times this) exceeds this, the "
                                    "controller fades back to the plain loop (no play, twist or Coulomb "
                                    "compensation), fully at 1.25 times it: the loop cannot place a crossing in "
                                    "time for reversals that fast (0: never)", default=0.0, ge=0.0, le=1000.0)
    strong_reversal: float = q("N·m", "where the predicted torque reversed at least three times in the last "
                               "2·fade_time and every one of those excursions (past the hysteresis) swung at "
                               "least this far from zero, the fade on fast reversals does not apply "
                               "(fully where one swung half of it): a regular fast motion, whose crossings the "
                               "anticipation places in time, not broadband turbulence (0: the frequency alone "
                               "decides)", default=0.0, ge=0.0)
    preload: float = q("N·m", "where the compensation has faded out on weak swings, the feed-forward keeps "
                       "the shaft torque a flank has carried, up to this much, while the predicted torque "
                       "dwells near zero without reversing (it lets go smoothly as the torque reverses, and "
                       "takes hold only on a flank kept for half of fade_time): a gear held on its flank "
                       "does not float and land (0: none)",
                       default=0.0, ge=0.0, le=50.0)
    flank_dwell: float = q("s", "with a load encoder, where the compensation has faded: once the gear's contacts "
                           "on a flank last this long (fully at twice it), and while the predicted torque's "
                           "flank agrees, the motor is offset by half the play toward the flank the load "
                           "encoder says it rests on, so the load sits on its reference there; it moves only "
                           "after a landing, never planning a crossing (0: off)", default=0.0, ge=0.0, le=60.0)
    flank_acceleration: float = q("rad/s²", "largest acceleration of that offset: the load moves with it, "
                                  "so this times the seat's lever is what the pilot feels of it",
                                  default=0.05, gt=0.0, le=10.0)
    flank_speed: float = q("rad/s", "fastest that offset may change", default=0.02, gt=0.0, le=1.0)
    crossing_time: float = q("s", "the band widens so that a crossing at the present torque rate takes at "
                             "least this long (bounds the motor's acceleration across the gap)", default=0.0,
                             ge=0.0, le=1.0)
    anticipation: float = q("s", "how far ahead the crossing is scheduled (loop and drive delay): the predicted "
                            "torque's smooth part extrapolated by its rate, the load's Coulomb term taken at the "
                            "velocity the reference will have then", default=0.0,
                            ge=0.0, le=0.5)
    rate_filter_time: float = q("s", "time constant of a first-order low-pass on the predicted torque's rate "
                                "(a difference of the reference's, which a quantised reference makes jitter: "
                                "the anticipation and the band's widening multiply it) (0: unfiltered)",
                                default=0.0, ge=0.0, le=0.2)
    max_offset_speed: float = q("rad/s", "fastest the motor-side offset (twist) may change", default=0.2, gt=0.0)
    max_offset_acceleration: float = q("rad/s²", "largest acceleration of the offset (bounds the feed-forward "
                                       "torque Ĵm·z̈d a crossing asks for)", default=2.0, gt=0.0)
    offset_bandwidth: float = q("rad/s", "the offset lands on its target as a critically damped second-order "
                                "system of this natural frequency instead of braking at full acceleration, "
                                "so that a jittering reference does not switch Ĵm·z̈d every cycle (0: "
                                "time-optimal, braking at max_offset_acceleration)", default=0.0, ge=0.0,
                                le=1000.0)
    static_torque_time: float = q("s", "time constant over which the static torque the model's weight and "
                                  "balance miss (a pilot heavier or lighter than the springs were set for) is "
                                  "learnt from what the position loop holds, and added to the predicted torque: "
                                  "the flank the gear rests on follows the weight it really carries (0: not "
                                  "learnt)", default=0.0, ge=0.0, le=60.0)
    max_static_torque: float = q("N·m", "bound on the learnt static torque", default=100.0, ge=0.0)
    gravity: GravityConfig = section(GravityConfig, "the weight and balance the inverse assumes")
    adaptation: PlayAdaptationConfig = section(PlayAdaptationConfig, "on-line estimate of the play")
    inertia: InertiaAdaptationConfig = section(InertiaAdaptationConfig, "on-line correction of the "
                                               "feed-forward inertia")


@dataclass(frozen=True, kw_only=True)
class PlayTablePoint:
    position: float = q("rad", "load position", required=True)
    play: float = q("rad", "total play measured there", required=True, ge=0.0, le=0.5)


@dataclass(frozen=True, kw_only=True)
class LinuxCncConfig:
    """Fixed compensation as LinuxCNC applies BACKLASH: ±play/2 by the sign of the commanded velocity,
    through a ramp limited in rate and acceleration, optionally with a play table by position."""

    type: Literal["linuxcnc"] = "linuxcnc"
    loop: PidConfig = field(metadata={"doc": "the position loop on the motor-side reference"})
    play: float = q("rad", "BACKLASH: total play", required=True, ge=0.0, le=0.5)
    max_velocity: float = q("rad/s", "fastest the compensation offset moves", default=0.05, gt=0.0)
    max_acceleration: float = q("rad/s²", "largest acceleration of the compensation offset", default=5.0, gt=0.0)
    table: tuple[PlayTablePoint, ...] = field(default=(), metadata={
        "doc": "play by load position, linearly interpolated (replaces play where given)"})


class ControllerConfig:
    """The configuration of a control law: the config dataclass of whichever registered controller
    its `type` names (gateway.control.registry lists them; plug-ins add more)."""

    type: str


@dataclass(frozen=True, kw_only=True)
class LimitsConfig:
    max_torque: float = q("N·m", "largest commanded output torque", required=True, gt=0.0)
    max_slew: float = q("N·m/s", "largest rate of change of the commanded torque", required=True, gt=0.0)
    approach_speed: float = q("rad/s", "position loops: after enabling, join the reference from where the "
                              "axis stands at most this fast", default=0.05, gt=0.0)
    approach_acceleration: float = q("rad/s²", "speed loops: after enabling, join the reference speed from the "
                                     "axis' speed at most this fast", default=20.0, gt=0.0)


@dataclass(frozen=True, kw_only=True)
class WatchdogConfig:
    feedback_timeout: float = q("s", "fault and zero torque after this long without feedback",
                                default=0.02, gt=0.0, le=10.0)
    enable_timeout: float = q("s", "fault if the drive has not enabled after this long", default=0.5, gt=0.0, le=60.0)
    max_position_error: float = q("rad", "position loops: fault if |reference − motor position| exceeds this",
                                  default=0.1, gt=0.0)
    max_speed_error: float = q("rad/s", "speed loops: fault if |reference − motor speed| exceeds this",
                               default=100.0, gt=0.0)
    max_encoder_step: float = q("rad", "fault if an encoder moves between two feedbacks by more than this beyond "
                                "what the reported speed explains (for the load encoder, which reports none, the "
                                "speed of its last step, or that plus half the motor's change of speed since): a "
                                "jumping or slipping encoder", default=0.01, gt=0.0)
    max_encoder_disagreement: float | None = q(
        "rad", "with a load encoder: fault if motor minus load angle, from its value at enabling and less the "
        "twist the shaft torque explains (the command through the drive's delay and lag, less the motor's "
        "inertia torque, over the stiffness), exceeds this: a stuck or slipping encoder; default play + "
        "0.5 x max_torque / stiffness", default=None, gt=0.0)
    encoder_disagreement_time: float = q("s", "how long the encoders may disagree before the fault (a gap "
                                         "crossing's transient, a late command on a busy host)",
                                         default=0.02, ge=0.0, le=1.0)


@dataclass(frozen=True, kw_only=True)
class MotionConfig:
    """What the axis accepts from the motion software, and where it parks."""

    soft_min: float = q("rad", "soft position limit, low (load side, from the park position's zero)", default=-0.15)
    soft_max: float = q("rad", "soft position limit, high", default=0.15)
    max_velocity: float = q("rad/s", "fastest the reference may move", default=1.0, gt=0.0)
    max_acceleration: float = q("rad/s²", "largest reference acceleration (3 rad/s²: 0.9 m/s² at a 0.3 m crank)",
                                default=3.0, gt=0.0)
    park_position: float = q("rad", "where the axis parks", default=0.0)
    park_speed: float = q("rad/s", "how fast it goes there", default=0.05, gt=0.0)
    reference_bandwidth: float = q("rad/s", "after the limited ramp that follows the motion software's stream, "
                                   "the reference passes a critically damped second-order low-pass of this "
                                   "natural frequency: its acceleration (and every feed-forward of it) is smooth "
                                   "instead of switching between ±max_acceleration every cycle on a stream of "
                                   "steps; it lags 2/ω at constant speed (20 ms at 100 rad/s) and stays within "
                                   "the limits. 0: the ramp's output as it is (the default: input.interpolation "
                                   "= b-spline already makes a smooth target)", default=0.0, ge=0.0, le=2000.0)


@dataclass(frozen=True, kw_only=True)
class InputConfig:
    """Motion setpoints from the motion software: over UDP (absent port: the built-in cue), or as
    SETPOINT frames on the bus (source = can)."""

    source: Literal["udp", "can"] = q("", "where setpoints come from: UDP datagrams, or SETPOINT frames on the bus",
                                      default="udp")
    can_rate: float = q("Hz", "source = can: the rate of each axis' SETPOINT frames (for the bus budget)",
                        default=100.0, gt=0.0, le=4000.0)
    host: str = q("", "address the listener binds to (keep 127.0.0.1 unless the motion PC is remote)",
                  default="127.0.0.1")
    port: int = q("", "UDP port (0: no listener; the built-in cue drives the axes, or with source = can the "
                      "SETPOINT frames do; with source = can it must be 0)", default=0, ge=0, le=65535)
    format: Literal["auto", "native", "text"] = q(
        "", "native: lashgate's binary datagram; text: FlyPT Mover / SimTools style numbers; auto: by content",
        default="auto")
    timeout: float = q("s", "park when no valid datagram came for this long", default=0.5, gt=0.0, le=60.0)
    intensity: float = q("1", "scale applied to every target before the soft limits", default=1.0, ge=0.0, le=1.0)
    interpolation: Literal["b-spline", "hold"] = q(
        "", "how each axis' target is rebuilt between samples: b-spline, the samples as the control points of "
            "a cubic B-spline on the stream's own (de-jittered) clock, with continuous velocity and "
            "acceleration, 2 sample periods plus interpolation_margin behind the newest sample; hold, the "
            "newest sample as it is, with the speed between the last two (least latency, and an acceleration "
            "that jumps at every sample: set motion.reference_bandwidth, 100 rad/s, to smooth it)",
        default="b-spline")
    interpolation_margin: float = q("1", "interpolation = b-spline: extra latency, in sample periods, that a late "
                                         "sample may use up before the curve runs out of samples",
                                    default=0.25, ge=0.0, le=1.0)
    status_socket: str = q("", "Unix socket of the status and command interface ('' for none)",
                           default="/run/lashgate/lashgate.sock")
    allow: tuple[str, ...] = q("", "the sender addresses datagrams are taken from (default: this host only)",
                               default=("127.0.0.1", "::1"))
    key_file: Optional[str] = q("", "a file (mode 0600) holding the shared key: every native datagram must then "
                                    "carry its HMAC-SHA256 (version 2), and text datagrams are refused; with "
                                    "source = can, every SETPOINT frame its MAC in the gateway's session",
                                default=None)
    trusted_bus: bool = q("", "source = can without key_file: take unsigned SETPOINT frames, declaring that nothing "
                              "but the drives, this gateway and the motion hardware can reach the bus (otherwise "
                              "arming is refused)", default=False)


@dataclass(frozen=True, kw_only=True)
class RealtimeConfig:
    """The real-time set-up of a dedicated machine (all off by default; `lashgate status` and the
    summary say what was applied). Needs CAP_SYS_NICE and CAP_IPC_LOCK (the systemd unit grants
    them) or root; what the host refuses is reported, and the run goes on without it."""

    priority: int = q("", "SCHED_FIFO priority of the process (1-98; 0: the normal scheduler)", default=0, ge=0,
                      le=98)
    lock_memory: bool = q("", "lock all memory (mlockall): no page fault in the cycle", default=False)
    cpus: tuple[int, ...] = q("", "the CPUs the process may run on (empty: any); an isolated CPU (isolcpus) "
                                  "keeps other work off the loop", default=())
    gc: Literal["default", "quiet"] = q(
        "", "quiet: the objects made at start are frozen out of the garbage collector and its automatic runs are "
        "off; the youngest generation is collected after a cycle's frames are out, every gc_every cycles",
        default="default")
    gc_every: int = q("", "gc = quiet: cycles between collections of the youngest generation", default=50, ge=1,
                      le=100000)


@dataclass(frozen=True, kw_only=True)
class MetricsConfig:
    """A Prometheus/OpenMetrics endpoint of the service (opt-in): machine state, per-axis tracking
    and torque, faults by reason, frames and bus trouble, lateness and latency, datagrams by fate."""

    port: int = q("", "HTTP port of /metrics (0: no endpoint)", default=0, ge=0, le=65535)
    host: str = q("", "address it binds to (metrics tell how the machine runs: keep it on this host unless a "
                      "firewall guards it)", default="127.0.0.1")
    period: float = q("s", "how often the cycle publishes a fresh snapshot for the scrapes", default=0.1,
                      gt=0.0, le=60.0)


@dataclass(frozen=True, kw_only=True)
class AxisModelConfig:
    """What the gateway believes of the axis' mechanics: its encoder cross-check uses it. The
    emulator's truth is [axis.NAME.plant]; absent, this section takes the plant's values."""

    motor_inertia: float = q("kg·m²", "Ĵm, motor and gear input inertia referred to the output", required=True, gt=0.0)
    load_inertia: float = q("kg·m²", "Ĵl, load inertia", required=True, gt=0.0)
    stiffness: float = q("N·m/rad", "k̂s, gear and shaft torsional stiffness", required=True, gt=0.0)
    backlash: float = q("rad", "total play 2α", default=0.0, ge=0.0, le=0.5)

    @classmethod
    def of_plant(cls, plant: "PlantConfig") -> "AxisModelConfig":
        return cls(motor_inertia=plant.motor_inertia, load_inertia=plant.load_inertia,
                   stiffness=plant.shaft.stiffness, backlash=plant.shaft.backlash)


@dataclass(frozen=True, kw_only=True)
class AxisConfig:
    node: int = q("", "CAN node id of the drive, within its profile's node range (native: 1 to 6)",
                   required=True, ge=0, le=127)
    plant: PlantConfig = field(metadata={"doc": "the mechanics (the emulator's truth)"})
    model: Optional[AxisModelConfig] = field(default=None, metadata={
        "doc": "the mechanics as the gateway believes them (absent: the plant's values)"})
    drive: DriveConfig = field(metadata={"doc": "the drive and its torque loop"})
    encoder: EncoderConfig = section(EncoderConfig, "encoders")
    load: LoadConfig = section(LoadConfig, "load torques (used by the emulator)")
    controller: ControllerConfig = field(metadata={
        "doc": "the control law: a table, the name of a [controllers.NAME], or a table with base = \"NAME\" "
               "(that controller with this table's keys laid over it)"})
    limits: LimitsConfig = field(metadata={"doc": "torque limits"})
    watchdog: WatchdogConfig = section(WatchdogConfig, "gateway-side watchdogs")
    cue: CueConfig = section(CueConfig, "the built-in motion cue")
    motion: MotionConfig = section(MotionConfig, "soft limits, rate limits and park position")


@dataclass(frozen=True, kw_only=True)
class MachineConfig:
    name: str = q("", "machine name", required=True)
    description: str = q("", "what this machine is", default="")
    cycle_hz: float = q("Hz", "control cycle (SYNC) rate", default=500.0, gt=0.0, le=4000.0)
    physics_hz: float = q("Hz", "emulator integration rate", default=20000.0, gt=0.0, le=1e6)
    heartbeat_period: float = q("s", "gateway heartbeat period", default=0.1, gt=0.0, le=60.0)
    bus: BusConfig = section(BusConfig, "the CAN bus")
    input: InputConfig = section(InputConfig, "motion setpoints from the motion software")
    metrics: MetricsConfig = section(MetricsConfig, "the service's Prometheus endpoint")
    realtime: RealtimeConfig = section(RealtimeConfig, "SCHED_FIFO, locked memory, CPU affinity, the collector")
    controllers: dict[str, ControllerConfig] = field(default_factory=dict, metadata={
        "doc": "named controllers, [controllers.NAME]; an axis may write controller = \"NAME\""})
    axes: dict[str, AxisConfig] = field(default_factory=dict, metadata={"doc": "the axes, [axis.NAME]"})
