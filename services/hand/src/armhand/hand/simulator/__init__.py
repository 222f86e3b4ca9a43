"""The simulated SSC-32: its own command parser, a servo model, a pty front end.

Independent of `armhand.hand.protocol` by design (see `parser`).
"""

from armhand.hand.simulator.model import DEFAULT_VERSION, Ssc32Model
from armhand.hand.simulator.ssc32_simulator import SSC32_BAUD_RATES, Ssc32Simulator

__all__ = ["DEFAULT_VERSION", "SSC32_BAUD_RATES", "Ssc32Model", "Ssc32Simulator"]
