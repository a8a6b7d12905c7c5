"""The edits made to CasADi's generated C, against a stored sample of its output.

`test_casadi_writes_the_stored_sample` fails first when CasADi's output changes (an
upgrade): regenerate the samples with `python -m tests.test_casadi_output`, read the diff,
and adapt `emit/casadi_output.py` where the edits no longer apply.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import casadi as ca
import pytest

from hovercraft_codegen.emit.casadi_output import api_kernels, for_api, generate_raw, without_metadata
from hovercraft_codegen.layout import VARIANTS, Variant

SAMPLES = Path(__file__).resolve().parent.parent / "data" / "casadi_output"
IDS = [v.prefix for v in VARIANTS]


def sample_functions(variant: Variant) -> list[ca.Function]:
    """A small kernel with what the real ones use: floor, sine, constants, two outputs."""
    x, y = ca.SX.sym("x", 2), ca.SX.sym("y")
    out = ca.vertcat(ca.sin(x[0]) * ca.floor(y * 0.5) + 1.5, x[1] / y)
    return [ca.Function(f"{variant.prefix}_kernel_sample", [x, y], [out, x[0] - 2e-3 * y],
                        ["x", "y"], ["u", "v"])]


def sample_path(variant: Variant, kind: str) -> Path:
    return SAMPLES / f"{variant.prefix}_{kind}.c"


@pytest.mark.parametrize("variant", VARIANTS, ids=IDS)
def test_casadi_writes_the_stored_sample(variant):
    raw, _ = generate_raw(sample_functions(variant), "sample", variant)
    assert raw == sample_path(variant, "raw").read_text(), (
        f"CasADi {ca.__version__} writes other C than the stored sample; see this module's docstring")


@pytest.mark.parametrize("variant", VARIANTS, ids=IDS)
def test_the_edits_of_the_stored_sample(variant):
    edited = for_api(sample_path(variant, "raw").read_text(), variant)
    assert edited == sample_path(variant, "edited").read_text()
    assert api_kernels(sample_functions(variant), "sample", variant) == edited
    assert f"={variant.prefix}_floor(" in edited and not re.search(r"=floorf?\(", edited)
    assert "casadi_s0" not in edited and "_n_in" not in edited
    if variant.single:
        assert "sinf(" in edited and "1.5000000000000000e+00F" in edited


def test_a_missing_anchor_names_the_change():
    raw = sample_path(VARIANTS[0], "raw").read_text()
    with pytest.raises(RuntimeError, match="CasADi output changed"):
        without_metadata(raw.replace("/* Configuration this file was compiled with */", ""))


def update() -> None:
    """Rewrite the stored samples from the installed CasADi."""
    SAMPLES.mkdir(parents=True, exist_ok=True)
    for variant in VARIANTS:
        raw, _ = generate_raw(sample_functions(variant), "sample", variant)
        sample_path(variant, "raw").write_text(raw)
        sample_path(variant, "edited").write_text(for_api(raw, variant))
    print(f"wrote {len(VARIANTS) * 2} samples to {SAMPLES}", file=sys.stderr)


if __name__ == "__main__":
    update()
