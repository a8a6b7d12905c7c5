"""Processor-in-the-loop: the float32 controller's Cortex-M4F firmware flying the simulated
plant from an emulated core (QEMU's mps2-an386), against the host's double build."""

from .flight import COMMAND_TOLERANCE, POSITION_TOLERANCE_M, PilResult, fly
from .link import PilError

__all__ = ["fly", "PilResult", "PilError", "POSITION_TOLERANCE_M", "COMMAND_TOLERANCE"]
