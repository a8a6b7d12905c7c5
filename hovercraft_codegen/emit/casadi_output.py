"""CasADi's generated C and every edit made to it, in one place.

CasADi writes the kernels; the edits below make them build warning-free under the strict
flags, use single-precision math in the float variant, inline `floor`, and drop what only
CasADi's own calling convention needs. Each edit names the text it expects and fails with
"CasADi output changed" when it is missing, and `tests/emit/test_casadi_output.py` compares the
raw output of the pinned CasADi with a stored sample: an upgrade fails there first.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Mapping
from pathlib import Path

import casadi as ca

from ..layout import Variant
from .rendering import render_template

__all__ = ["MATH", "DEFAULT_OPTIONS", "casadi_options", "generate_raw", "normalise", "emit_casadi",
           "without_metadata", "api_kernels", "for_api"]

MATH = ("sin", "cos", "tan", "atan2", "atan", "sqrt", "fabs", "floor", "fmod", "fmin", "fmax",
        "exp", "log", "pow", "tanh", "sinh", "cosh")


# CasADi code generator options beside the real type and the prefix, which follow the variant.
DEFAULT_OPTIONS: tuple[tuple[str, object], ...] = (
    ("casadi_int", "int"), ("with_header", True), ("with_export", False))


def casadi_options(variant: Variant, options: Mapping[str, object] | None = None) -> dict[str, object]:
    """The options of CasADi's code generator for one precision."""
    chosen = dict(DEFAULT_OPTIONS) if options is None else dict(options)
    return {"casadi_real": variant.real, **chosen, "prefix": f"{variant.prefix}_casadi_"}


def generate_raw(functions: list[ca.Function], name: str, variant: Variant,
                 options: Mapping[str, object] | None = None) -> tuple[str, str]:
    """CasADi's own output for `functions`, unedited: (name.c, name.h)."""
    generator = ca.CodeGenerator(f"{name}.c", casadi_options(variant, options))
    for function in functions:
        generator.add(function)
    with tempfile.TemporaryDirectory() as scratch:
        generator.generate(scratch + "/")
        return Path(scratch, f"{name}.c").read_text(), Path(scratch, f"{name}.h").read_text()


def emit_casadi(functions: list[ca.Function], name: str, variant: Variant,
                options: Mapping[str, object] | None = None) -> tuple[str, str]:
    """`functions` through CasADi's code generator, as (C source of name.c, header)."""
    source, header = generate_raw(functions, name, variant, options)
    if re.search(r"\b(w|iw)\[", source):
        raise RuntimeError("the kernels use work memory; the API passes none")
    return normalise(source, variant), normalise(header, variant)


def api_kernels(functions: list[ca.Function], name: str, variant: Variant,
                options: Mapping[str, object] | None = None) -> str:
    """The kernels for inclusion in the API's translation unit (see `for_api`)."""
    source, _ = emit_casadi(functions, name, variant, options)
    return _static_entry_points(without_metadata(source))


def for_api(raw: str, variant: Variant) -> str:
    """A raw CasADi source as the API includes it: normalised, no metadata, static entry
    points, so that the compiler inlines them into the API."""
    return _static_entry_points(without_metadata(normalise(raw, variant)))


def _static_entry_points(source: str) -> str:
    return _sub(r"^int (\w+_kernel_\w+\(const casadi_real\*\* arg, )", r"static int \1", source)


_METADATA = re.compile(
    r"^[^\n]*\b\w+_(?:checkout|release|incref|decref|n_in|n_out|default_in|name_in|name_out|"
    r"sparsity_in|sparsity_out|work|work_bytes|casadi_version|casadi_int_size|casadi_real_size)"
    r"\([^\n]*\{", re.MULTILINE)


def without_metadata(source: str) -> str:
    """Drop CasADi's introspection functions and sparsity patterns: they serve callers of
    its own calling convention, and the API is the only caller of these kernels."""
    kept, start = [], 0
    while (match := _METADATA.search(source, start)) is not None:
        kept.append(source[start:match.start()])
        start = _block_end(source, match.end() - 1)
    text = "".join(kept) + source[start:]
    text = _sub(r"^static const casadi_int casadi_s\d+\[\d+\] = \{[^}\n]*\};\n", "", text)
    text = _sub(r"^#define casadi_s\d+ CASADI_PREFIX\(s\d+\)\n", "", text)
    text = _sub(r"^/\* Configuration this file was compiled with \*/\n", "", text)
    return re.sub(r"\n{3,}", "\n\n", text)


def _block_end(text: str, opening: int) -> int:
    """The index just past the line that closes the brace at `opening`."""
    depth = 0
    for index in range(opening, len(text)):
        depth += {"{": 1, "}": -1}.get(text[index], 0)
        if depth == 0:
            return text.index("\n", index) + 1
    raise RuntimeError("CasADi output changed: unbalanced braces")


def _sub(pattern: str, replacement: str, text: str, *, required: bool = True) -> str:
    result, count = re.subn(pattern, replacement, text, flags=re.MULTILINE)
    if required and count == 0:
        raise RuntimeError(f"CasADi output changed: no match for {pattern!r}")
    return result


def normalise(text: str, variant: Variant) -> str:
    """Make CasADi's output build warning-free under -Wall -Wextra -pedantic (and, for
    float, -Wdouble-promotion): mark unused parameters, use single-precision math."""
    text = _sub(r"^(static int \w+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                r"casadi_int\* iw, casadi_real\* w, int mem\) \{)$",
                r"\1\n  (void)iw; (void)w; (void)mem;", text, required=False)
    text = _sub(r"^(void \w+_release\(int mem\) \{)$", r"\1\n  (void)mem;", text, required=False)
    text = _sub(r"^(casadi_real \w+_default_in\(casadi_int i\) \{)$", r"\1\n  (void)i;", text,
                required=False)
    if variant.single:
        text = re.sub(r"\b(" + "|".join(MATH) + r")\(", r"\1f(", text)
        text = re.sub(r"(?<![\w.])(\d+\.\d*(?:e[+-]?\d+)?|\d+e[+-]?\d+)(?![\w.])", r"\1F", text)
    return _inline_floor(text, variant)


def _inline_floor(text: str, variant: Variant) -> str:
    """Replace the libm floor by an inline one (templates/floor.c.jinja): x86-64 before SSE4.1
    and the Cortex-M4 have no rounding instruction, and the call was a sixth of the step."""
    call = "floorf(" if variant.single else "floor("
    anchor = f"#define casadi_real {variant.real}\n#endif\n"
    if call not in text or anchor not in text:
        return text
    helper = render_template(
        "floor.c.jinja", prefix=variant.prefix, real=variant.real, bits=23 if variant.single else 52,
        integral="8388608.0F" if variant.single else "4503599627370496.0",
        cast="long" if variant.single else "long long", fabs="fabsf" if variant.single else "fabs",
        one="1.0F" if variant.single else "1.0")
    text = text.replace(call, f"{variant.prefix}_floor(")
    return text.replace(anchor, anchor + helper, 1)
