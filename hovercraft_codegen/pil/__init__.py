"""Processor-in-the-loop: the float32 controller's Cortex-M4F firmware flying the simulated
plant from an emulated core (QEMU's mps2-an386), against the host's double build."""

from .flight import REPLAY_TOLERANCE, PilResult, fly, replay_tolerance
from .link import PilError

__all__ = ["fly", "PilResult", "PilError", "REPLAY_TOLERANCE", "replay_tolerance"]
