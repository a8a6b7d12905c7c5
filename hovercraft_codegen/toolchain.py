"""The compiler flags of the generated C, in one place (standard library only).

`runtime.build` compiles with them, the Makefile, the tests and the benchmark read them
(`python -m hovercraft_codegen.runtime.build --flags NAME`), and the manifest of every
generated folder records them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["BuildConfig", "FLAG_SETS"]


@dataclass(frozen=True)
class BuildConfig:
    """How the generated C is built.

    strict: the host check of the checked-in C (C99, every warning an error);
    extension: the CPython extensions that `load_generated` builds;
    cortex_m4: added to `strict` for the float variant on a Cortex-M4F (single-precision
    FPU, hard-float ABI; any double promotion is an error);
    benchmark: the timing build of the C step;
    fmu: the shared library inside the FMU (only the FMI entry points exported);
    flight: the simulation's C flight loop, an extension whose runs OpenMP spreads over
    the cores;
    analysis: added to `strict` (host) and `embedded` (Cortex-M4F) by `make check-c`
    (hovercraft_codegen.quality), with gcc's static analyser;
    python_api: the configuration of the Python and numpy C APIs every CPython binding is
    compiled with (`extension`, `flight` and `make check-c` add it): sizes as Py_ssize_t,
    numpy's API without its deprecated part.
    """

    compiler: str = "gcc"
    cross_compiler: str = "arm-none-eabi-gcc"
    strict: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
    extension: tuple[str, ...] = ("-O2", "-fPIC", "-shared", "-Wall")
    cortex_m4: tuple[str, ...] = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard",
                                  "-mfpu=fpv4-sp-d16", "-Wdouble-promotion")
    benchmark: tuple[str, ...] = ("-std=c99", "-O2")
    fmu: tuple[str, ...] = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall",
                            "-Wextra", "-Werror")
    flight: tuple[str, ...] = ("-O2", "-fPIC", "-shared", "-Wall", "-fopenmp")
    analysis: tuple[str, ...] = ("-Wconversion", "-Wshadow", "-Wcast-qual", "-Wstrict-prototypes",
                                 "-Wmissing-prototypes", "-Wfloat-equal", "-Wundef", "-fanalyzer")
    python_api: tuple[str, ...] = ("-DPY_SSIZE_T_CLEAN", "-DNPY_NO_DEPRECATED_API=NPY_1_7_API_VERSION")

    def flags(self, name: str) -> tuple[str, ...]:
        """One set of flags by name (FLAG_SETS); `embedded` is strict + cortex_m4."""
        if name == "embedded":
            return self.strict + self.cortex_m4
        if name not in FLAG_SETS:
            raise ValueError(f"flag set {name!r}: expected one of {', '.join(FLAG_SETS)}")
        return getattr(self, name)

    def manifest(self) -> dict:
        return {key: list(value) if isinstance(value, tuple) else value
                for key, value in asdict(self).items()}


FLAG_SETS = ("strict", "extension", "cortex_m4", "benchmark", "fmu", "flight", "analysis",
             "python_api", "embedded")
