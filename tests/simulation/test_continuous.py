"""The continuous-time loop's integration against an independent one: the same vector field
integrated by scipy at tolerances 10⁴ tighter, computed here."""

import numpy as np
from scipy.integrate import solve_ivp

from hovercraft_codegen.simulation import continuous

ACCURACY = 1e-6  # of every state on the tick grid, against the tight integration


def test_the_continuous_loop_is_integrated_to_1e_6_of_every_state(design, monkeypatch):
    """One second of the nominal flight (its start: the observers' transient and the torque's
    saturation). The loop's own integration stays within 1e-6 of DOP853 at rtol = atol =
    1e-13 (it is about 1e-8 off); the same integration at scipy's default atol (1e-6) is about
    1e-5 off, most in ω (beside rtol = 1e-9, atol sets the tolerance of every state below 1000
    in size): the bound lies between."""
    seen = {}

    def recorded(rhs, span, z0, **options):
        solution = solve_ivp(rhs, span, z0, **options)
        seen.update(rhs=rhs, span=span, z0=z0, grid=options["t_eval"], y=solution.y)
        return solution

    monkeypatch.setattr(continuous, "solve_ivp", recorded)
    continuous.continuous_errors(design, "nominal", 1.0)
    fly = lambda **tolerances: solve_ivp(seen["rhs"], seen["span"], seen["z0"], method="DOP853",  # noqa: E731
                                         t_eval=seen["grid"], **tolerances).y
    tight = fly(rtol=1e-13, atol=1e-13)
    assert len(seen["grid"]) == 46 and seen["grid"][-1] == 1.0
    assert np.abs(seen["y"] - tight).max() < ACCURACY
    assert np.abs(fly(rtol=1e-9) - tight).max() > ACCURACY
