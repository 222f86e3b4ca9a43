"""The simulated CR1-571 controller: its own MELFA parser, a controller model, a pty front end.

Independent of `armhand.arm.protocol` by design (see `melfa_syntax`).
"""

from armhand.arm.simulator.controller import (
    INITIAL_Q,
    ControllerSnapshot,
    CR1Controller,
    MotionRecord,
)
from armhand.arm.simulator.cr1_simulator import CR1_FRAMING, CR1Simulator

__all__ = ["CR1_FRAMING", "INITIAL_Q", "CR1Controller", "CR1Simulator", "ControllerSnapshot", "MotionRecord"]
