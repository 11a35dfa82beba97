"""The service's metrics, in Prometheus's text format (docs: README, "Metrics"). Sans-I/O.

The real-time loop publishes a snapshot every `metrics.period` (the status document the control
socket serves, and the runner's histograms read into buckets); scrapes read only the latest
snapshot, from the HTTP server's thread, so a scrape never touches the cores. Faults are counted
by reason as the snapshots see them appear.

    lashgate_machine_state{state}                 1 for the supervisor's state, 0 for the others
    lashgate_axis_state{axis,state}               1 for each axis' state
    lashgate_axis_tracking_error_radians{axis}    reference − position (load, else motor)
    lashgate_axis_torque_newton_metres{axis}      the torque commanded
    lashgate_axis_backlash_estimate_radians{axis} the compensator's play estimate (where it has one)
    lashgate_axis_compensation_ratio{axis}        the share of the play compensated now (where it fades)
    lashgate_axis_faults_total{axis,reason}       faults, by their reason's kind
    lashgate_axis_feedback_total{axis}            feedback frames taken
    lashgate_axis_missed_cycles_total{axis}       cycles without fresh feedback
    lashgate_frames_total{direction}              frames sent and received
    lashgate_bus_errors_total{kind}               send errors, error frames, bad frames, foreign masters
    lashgate_cycles_total, lashgate_late_cycles_total
    lashgate_cycle_lateness_seconds               histogram: how late each cycle started
    lashgate_frame_latency_seconds                histogram: frame in to frame out
    lashgate_input_datagrams_total{fate}          accepted, and each reason a datagram was dropped
    lashgate_input_period_seconds                 the motion stream's period, as its clock finds it
    lashgate_input_latency_seconds                how far the rebuilt targets run behind the newest samples
"""

from __future__ import annotations

import re
import threading

from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, HistogramMetricFamily

from gateway.axis import AxisState
from gateway.machine import MachineState

BUCKETS = (50e-6, 100e-6, 200e-6, 500e-6, 1e-3, 2e-3, 5e-3, 10e-3, 20e-3, 50e-3)  # s


def reason_kind(reason: str) -> str:
    """A fault reason without its numbers (a label must not take a new value at every fault)."""
    kind = re.sub(r"[-+]?\d[\d.e+-]*", "N", reason.split(" (")[0])
    return kind[:80]


class MetricsBook:
    def __init__(self):
        self._lock = threading.Lock()
        self._snapshot: dict | None = None
        self._faults: dict[tuple[str, str], int] = {}
        self._seen: dict[str, str | None] = {}

    # --------------------------------------------------------------- the cycle's side
    def publish(self, status: dict, lateness, latency) -> None:
        """A fresh snapshot: the status document and the runner's two histograms."""
        for axis, a in status["axes"].items():
            fault = a["fault"]
            if fault and fault != self._seen.get(axis):
                key = (axis, reason_kind(fault))
                self._faults[key] = self._faults.get(key, 0) + 1
            self._seen[axis] = fault
        snap = {"status": status, "faults": dict(self._faults),
                "lateness": (lateness.cumulative(list(BUCKETS)), lateness.count, lateness.total()),
                "latency": (latency.cumulative(list(BUCKETS)), latency.count, latency.total())}
        with self._lock:
            self._snapshot = snap

    # --------------------------------------------------------------- the scrape's side
    def collect(self):
        with self._lock:
            snap = self._snapshot
        if snap is None:
            return
        st = snap["status"]
        g = GaugeMetricFamily("lashgate_machine_state", "1 for the supervisor's present state", labels=["state"])
        for s in MachineState:
            g.add_metric([s.value], 1.0 if s.value == st["state"] else 0.0)
        yield g
        axis_state = GaugeMetricFamily("lashgate_axis_state", "1 for each axis' present state", labels=["axis", "state"])
        error = GaugeMetricFamily("lashgate_axis_tracking_error_radians", "reference minus position", labels=["axis"])
        torque = GaugeMetricFamily("lashgate_axis_torque_newton_metres", "torque commanded", labels=["axis"])
        estimate = GaugeMetricFamily("lashgate_axis_backlash_estimate_radians", "the compensator's play estimate",
                                     labels=["axis"])
        share = GaugeMetricFamily("lashgate_axis_compensation_ratio", "the share of the play compensated now",
                                  labels=["axis"])
        feedback = CounterMetricFamily("lashgate_axis_feedback", "feedback frames taken", labels=["axis"])
        missed = CounterMetricFamily("lashgate_axis_missed_cycles", "cycles without fresh feedback", labels=["axis"])
        for name, a in st["axes"].items():
            for s in AxisState:
                axis_state.add_metric([name, s.value], 1.0 if s.value == a["state"] else 0.0)
            error.add_metric([name], a["error"])
            torque.add_metric([name], a["torque"])
            if a["backlash_estimate"] is not None:
                estimate.add_metric([name], a["backlash_estimate"])
            if a.get("compensation") is not None:
                share.add_metric([name], a["compensation"])
            feedback.add_metric([name], a["feedback"])
            missed.add_metric([name], a["missed_cycles"])
        yield from (axis_state, error, torque, estimate, share, feedback, missed)
        faults = CounterMetricFamily("lashgate_axis_faults", "faults by reason", labels=["axis", "reason"])
        for (axis, reason), n in sorted(snap["faults"].items()):
            faults.add_metric([axis, reason], n)
        yield faults
        bus = st.get("bus", {})
        frames = CounterMetricFamily("lashgate_frames", "CAN frames", labels=["direction"])
        frames.add_metric(["sent"], bus.get("frames_sent", 0))
        frames.add_metric(["received"], bus.get("frames_received", 0))
        yield frames
        errors = CounterMetricFamily("lashgate_bus_errors", "bus trouble by kind", labels=["kind"])
        for kind in sorted(k for k in bus if k not in ("frames_sent", "frames_received")):
            if isinstance(bus[kind], (int, float)):
                errors.add_metric([kind], bus[kind])
        yield errors
        timing = st.get("timing", {})
        yield CounterMetricFamily("lashgate_cycles", "control cycles run", value=timing.get("cycles", 0))
        yield CounterMetricFamily("lashgate_late_cycles", "cycles started late or skipped",
                                  value=timing.get("late_cycles", 0))
        for key, metric, text in (("lateness", "lashgate_cycle_lateness_seconds", "how late each cycle started"),
                                  ("latency", "lashgate_frame_latency_seconds", "frame in to frame out")):
            cumulative, count, total = snap[key]
            buckets = [(f"{b:g}", c) for b, c in zip(BUCKETS, cumulative)] + [("+Inf", count)]
            yield HistogramMetricFamily(metric, text, buckets=buckets, sum_value=total)
        inp = st["input"]
        datagrams = CounterMetricFamily("lashgate_input_datagrams", "motion datagrams by fate", labels=["fate"])
        datagrams.add_metric(["accepted"], inp["accepted"])
        for fate, n in sorted(inp["dropped"].items()):
            datagrams.add_metric([fate], n)
        yield datagrams
        for key, metric, text in (("period", "lashgate_input_period_seconds", "the motion stream's period"),
                                  ("latency", "lashgate_input_latency_seconds",
                                   "how far the rebuilt targets run behind the newest samples")):
            if inp.get(key) is not None:
                yield GaugeMetricFamily(metric, text, value=inp[key])
