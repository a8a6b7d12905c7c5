"""The host end of the processor-in-the-loop link: QEMU's mps2-an386 (a Cortex-M4F) running
the firmware, its UART0 on QEMU's stdio, one frame each way per tick.

QEMU runs with `-icount shift=7`: every instruction advances the virtual clock by 2⁷ ns, so
the board's SysTick (clocked at 25 MHz) counts 3.2 per instruction executed. The firmware
sleeps (WFI) while it waits for a byte, which stops that clock, and reports the counts of
each call; the host turns them into instructions with the calibration the target sends at
start-up (counts around 1000 NOPs), checked against the 3.2 expected.
"""

from __future__ import annotations

import re
import selectors
import shutil
import struct
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import BuildError, VerdictError
from ..layout import COMMAND, MEASUREMENT, OBSERVER
from .firmware import FIRMWARE_SOURCES

__all__ = ["PilError", "QEMU", "ICOUNT_SHIFT", "COUNTS_PER_INSTRUCTION", "Hello", "Tick",
           "TargetSession", "protocol", "qemu_command"]

QEMU = "qemu-system-arm"
MACHINE = "mps2-an386"
ICOUNT_SHIFT = 7
SYSTICK_HZ = 25e6  # the board's CPU clock, SysTick's source
COUNTS_PER_INSTRUCTION = 2**ICOUNT_SHIFT * 1e-9 * SYSTICK_HZ
CALIBRATION_TOLERANCE = 0.01
ANSWER_TIMEOUT_S = 20.0
# The frames' payloads: the structs' reals as float32, in the C layout's order.
OBSERVER_FORMAT = f"<i{OBSERVER.size}f"
COMMAND_FORMAT = f"<i{COMMAND.size}f{OBSERVER.size}f2I"
FORMATS = {"HELLO": "<5I", "INIT": f"<{MEASUREMENT.size}f", "STEP": f"<I{MEASUREMENT.size}f",
           "END": "<", "OBSERVER": OBSERVER_FORMAT,
           "COMMAND": COMMAND_FORMAT, "REPORT": "<2I", "FAULT": "<2I", "ERROR": "<I"}
CHECKS = {"DATA": ".data copied from flash", "BSS": ".bss zeroed", "FPU": "FPU enabled"}


class PilError(VerdictError):
    """The firmware did not fly its flight on the target: it faulted, failed a start-up
    check, stopped answering or exited early (the command line exits 1)."""


class LinkMismatch(RuntimeError):
    """The host and the firmware disagree on the link or the measurement: a bug (exit 3)."""


@cache
def protocol() -> dict[str, int]:
    """The link's constants, read from the firmware's header (the one place they live), with
    each frame's size checked against the host's struct format."""
    text = (FIRMWARE_SOURCES / "pil_target.h").read_text()
    values = {name: int(value.rstrip("u"), 0)
              for name, value in re.findall(r"#define PIL_(\w+) (0x[0-9A-F]+u?|\d+u?)\b", text)}
    for frame, fmt in FORMATS.items():
        if struct.calcsize(fmt) != values[f"{frame}_BYTES"]:
            raise LinkMismatch(f"frame {frame}: {struct.calcsize(fmt)} bytes on the host, "
                               f"{values[f'{frame}_BYTES']} on the target")
    return values


@dataclass(frozen=True)
class Hello:
    """What the target reports at start-up."""

    version: int
    checks: int
    read_counts: int         # SysTick counts between two back-to-back reads
    calibration_counts: int  # counts around PIL_CALIBRATION_NOPS NOPs
    stack_size: int          # bytes reserved for the stack

    @property
    def counts_per_instruction(self) -> float:
        return (self.calibration_counts - self.read_counts) / protocol()["CALIBRATION_NOPS"]

    def failed_checks(self) -> list[str]:
        p = protocol()
        return [text for name, text in CHECKS.items() if not self.checks & p[f"CHECK_{name}"]]


@dataclass(frozen=True)
class Tick:
    """The target's answer to one measurement."""

    status: int
    command: tuple[float, float]
    observer: np.ndarray        # (OBSERVER.size,) float32
    reference_counts: int
    step_counts: int


def qemu_command(elf: Path, trace: Path | None = None,
                 ranges: Sequence[tuple[int, int]] = ()) -> list[str]:
    """QEMU on the firmware; with `trace`, a log of the blocks translated and run within
    `ranges` ((address, size) of the functions to follow)."""
    command = [QEMU, "-M", MACHINE, "-display", "none", "-monitor", "none", "-serial", "stdio",
               "-semihosting-config", "enable=on,target=native",
               "-icount", f"shift={ICOUNT_SHIFT},align=off,sleep=off", "-kernel", str(elf)]
    if trace is not None:
        command += ["-d", "in_asm,exec,nochain", "-D", str(trace),
                    "-dfilter", ",".join(f"0x{a:x}+0x{n:x}" for a, n in ranges)]
    return command


class TargetSession:
    """One QEMU process running the firmware; a context manager that always ends it."""

    def __init__(self, elf: Path, trace: Path | None = None,
                 ranges: Sequence[tuple[int, int]] = ()):
        if shutil.which(QEMU) is None:
            raise BuildError(f"{QEMU} not found; run `make toolchain` (installs qemu-system-arm)")
        self._log = tempfile.TemporaryFile()
        self._process = subprocess.Popen(qemu_command(elf, trace, ranges), stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, stderr=self._log, bufsize=0)
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._process.stdout, selectors.EVENT_READ)
        try:
            self.hello = Hello(*self._expect("HELLO"))
            self._check_hello()
        except BaseException:  # not yet a context manager: end the emulator here
            self.close()
            raise

    def __enter__(self) -> "TargetSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._process.poll() is None:
            self._process.kill()
        self._process.wait()
        self._selector.close()
        for pipe in (self._process.stdin, self._process.stdout):
            pipe.close()
        self._log.close()

    def _check_hello(self) -> None:
        if self.hello.version != protocol()["VERSION"]:
            raise LinkMismatch(f"firmware speaks link version {self.hello.version}, "
                               f"the host {protocol()['VERSION']}")
        if failed := self.hello.failed_checks():
            raise PilError("startup on the target: not " + ", ".join(failed))
        ratio = self.hello.counts_per_instruction / COUNTS_PER_INSTRUCTION
        if abs(ratio - 1) > CALIBRATION_TOLERANCE:
            raise BuildError(f"this {QEMU} counts {self.hello.counts_per_instruction:.3f} SysTick "
                             f"per instruction, expected {COUNTS_PER_INSTRUCTION:.3f} under "
                             f"-icount shift={ICOUNT_SHIFT}: its timing is not usable")

    def instructions(self, counts: int) -> int:
        """SysTick counts between two reads → instructions executed between them."""
        return round((counts - self.hello.read_counts) / self.hello.counts_per_instruction)

    def _send(self, frame: str, *values) -> None:
        payload = bytes([protocol()[f"OP_{frame}"]]) + struct.pack(FORMATS[frame], *values)
        try:
            self._process.stdin.write(payload)
        except BrokenPipeError:
            raise PilError(f"the emulator has exited: {self._diagnostics()}") from None

    def _read(self, size: int) -> bytes:
        data = b""
        while len(data) < size:
            if not self._selector.select(ANSWER_TIMEOUT_S):
                raise PilError(f"no answer from the target within {ANSWER_TIMEOUT_S:g} s")
            chunk = self._process.stdout.read(size - len(data))
            if not chunk:
                raise PilError(f"the emulator has exited: {self._diagnostics()}")
            data += chunk
        return data

    def _expect(self, frame: str) -> tuple:
        p = protocol()
        opcode = self._read(1)[0]
        if opcode == p["OP_FAULT"]:
            exception, pc = struct.unpack(FORMATS["FAULT"], self._read(p["FAULT_BYTES"]))
            raise PilError(f"the target faulted: exception {exception} at pc 0x{pc:08x}")
        if opcode == p["OP_ERROR"]:
            (sent,) = struct.unpack(FORMATS["ERROR"], self._read(p["ERROR_BYTES"]))
            raise PilError(f"the target refused opcode 0x{sent:02x}")
        if opcode != p[f"OP_{frame}"]:
            raise PilError(f"expected a {frame} frame from the target, got opcode 0x{opcode:02x}")
        return struct.unpack(FORMATS[frame], self._read(p[f"{frame}_BYTES"]))

    def _diagnostics(self) -> str:
        code = self._process.wait(timeout=5)
        self._log.seek(0)
        message = self._log.read().decode(errors="replace").strip()
        return f"exit status {code}" + (f": {message}" if message else "")

    def init(self, y: np.ndarray) -> tuple[int, np.ndarray]:
        """hovercraft_f32_init on the target: (status, observer)."""
        self._send("INIT", *np.asarray(y, np.float32))
        status, *observer = self._expect("OBSERVER")
        return status, np.array(observer, np.float32)

    def step(self, tick: int, y: np.ndarray) -> Tick:
        """reference_at(tick / rate) and step on the target."""
        self._send("STEP", tick, *np.asarray(y, np.float32))
        status, *reals, reference_counts, step_counts = self._expect("COMMAND")
        return Tick(status, tuple(reals[:COMMAND.size]), np.array(reals[COMMAND.size:], np.float32),
                    reference_counts, step_counts)

    def end(self) -> tuple[int, int]:
        """Stop the loop: (stack bytes used below the loop's frame, ticks run); the firmware
        exits through semihosting with status 0."""
        self._send("END")
        stack, ticks = self._expect("REPORT")
        try:
            code = self._process.wait(timeout=ANSWER_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise PilError("the target did not exit after the flight") from None
        if code != 0:
            raise PilError(f"the target exited with status {code}")
        return stack, ticks
