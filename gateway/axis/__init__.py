"""One axis of the gateway (`Axis`) and its pieces: feedback tracking, watchdogs, the encoder
cross-check and the state machine's transition table."""

from gateway.axis.axis import Axis, AxisStats
from gateway.axis.states import AxisEvent, AxisState, AxisStateMachine
from gateway.axis.tracking import FeedbackTracker, Unwrapper

__all__ = ["Axis", "AxisEvent", "AxisState", "AxisStateMachine", "AxisStats", "FeedbackTracker", "Unwrapper"]
