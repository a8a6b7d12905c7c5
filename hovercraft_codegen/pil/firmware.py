"""The target's firmware: the generated float32 controller, the startup code, the 45 Hz loop
and the linker script of the emulated board, cross-compiled with the project's embedded
flags and linked against newlib (nano) and its libm; built once per content."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from ..errors import BuildError
from ..paths import cache_root
from ..runtime.build import STRICT_FLAGS, BuildConfig, _content_key, compile_shared

__all__ = ["ARM_CC", "FIRMWARE_SOURCES", "Firmware", "build_firmware", "cortex_m4_flags",
           "link_flags"]

BUILD = BuildConfig()
ARM_CC = BUILD.cross_compiler
FIRMWARE_SOURCES = Path(__file__).resolve().parent / "firmware"
LINKER_SCRIPT = FIRMWARE_SOURCES / "mps2_an386.ld"
TARGET_SOURCES = ("startup.c", "pil_main.c")
CONTROLLER = "hovercraft_f32"
FIRMWARE_ROOT = cache_root() / "pil"


def cortex_m4_flags() -> tuple[str, ...]:
    """The embedded target's flags: BuildConfig's cortex_m4, the one place they are written."""
    return BUILD.cortex_m4


def link_flags(linker_script: Path = LINKER_SCRIPT) -> tuple[str, ...]:
    """Our own startup instead of newlib's crt0; newlib-nano; unused sections dropped."""
    return ("-nostartfiles", "--specs=nano.specs", f"-T{linker_script}", "-Wl,--gc-sections")


@dataclass(frozen=True)
class Firmware:
    """A linked firmware image and what it was built from."""

    elf: Path
    flags: tuple[str, ...]


def build_firmware(generated: Path, root: Path | None = None) -> Firmware:
    """Cross-compile and link the firmware around generated/hovercraft_f32.{h,c}."""
    if shutil.which(ARM_CC) is None:
        raise BuildError(f"{ARM_CC} not found; run `make toolchain` (installs gcc-arm-none-eabi)")
    controller = generated / f"{CONTROLLER}.c"
    if not controller.is_file() or not (generated / f"{CONTROLLER}.h").is_file():
        raise BuildError(f"{generated}: no {CONTROLLER}.c/.h; run `make generate`")
    sources = [*(FIRMWARE_SOURCES / name for name in TARGET_SOURCES), controller]
    flags = (*STRICT_FLAGS, *cortex_m4_flags())
    every = (*flags, *link_flags())
    headers = [generated / f"{CONTROLLER}.h", FIRMWARE_SOURCES / "pil_target.h", LINKER_SCRIPT]
    elf = (root or FIRMWARE_ROOT) / _content_key([*sources, *headers], every) / "firmware.elf"
    if not elf.exists():
        compile_shared(sources, elf, flags=every, include=[generated, FIRMWARE_SOURCES],
                       compiler=ARM_CC)
    return Firmware(elf, flags)
