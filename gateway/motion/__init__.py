"""Where references come from: the built-in motion cue (later: UDP and CAN setpoint sources)."""

from gateway.motion.cue import MotionCue

__all__ = ["MotionCue"]
