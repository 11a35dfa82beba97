"""The cost `lashgate tune` minimises over the training cases (lower is better).

Per case, the candidate against PID on the same case: r_rms (load tracking), r_shock (seat shock,
the load's acceleration beyond a zero-play twin's; both shocks against the same twin, PID's,
and a denominator of at least the perception threshold), r_torque (rms motor torque). Then

    cost = mean(ln r_rms + ln r_shock)                       the typical case, better or worse
         + 4 · mean(max(0, ln r_rms) + max(0, ln r_shock))   a case worse than PID weighs five times
         + 20 · mean(max(0, r_torque − 1.02))                torque beyond PID's + 2 % (heat)

so a candidate that beats PID on the median but loses it on some motions pays for those, which
is the library's goal ("never worse than PID in any case").
"""

from __future__ import annotations

import math
import statistics

WORSE_WEIGHT = 4.0
TORQUE_WEIGHT = 20.0
TORQUE_SLACK = 1.02


def cost(rows: list[dict]) -> float:
    if not rows:
        return math.inf
    typical = statistics.fmean(math.log(r["rms_over_pid"]) + math.log(max(r["shock_over_pid"], 1e-6)) for r in rows)
    worse = statistics.fmean(max(0.0, math.log(r["rms_over_pid"])) + max(0.0, math.log(max(r["shock_over_pid"], 1e-6)))
                             for r in rows)
    torque = statistics.fmean(max(0.0, r["torque_over_pid"] - TORQUE_SLACK) for r in rows)
    value = typical + WORSE_WEIGHT * worse + TORQUE_WEIGHT * torque
    return value if math.isfinite(value) else math.inf
