"""The paper's numbers: the experiment's design (section 6) and its measured errors
(Table 2). Plain data, no SymPy, so that reports can quote them cheaply."""

from __future__ import annotations

__all__ = ["EXPERIMENT", "TABLE_2"]

# Section 6: the experiment (vehicle, gains and reference as printed).
EXPERIMENT = {
    "vehicle": {"mass": 0.5, "inertia": 0.008},
    "controller": {"k1": 2.0, "k2": 1.0, "k3": 1.0, "delta": [-0.15, 0.0]},
    "observer": {"sigma_v": 30.0, "sigma_omega": 30.0, "zeta_v": 0.01, "zeta_omega": 0.002},
    "disturbance_bounds": {"fv_dot": 0.0, "fomega_dot": 0.0},
    "loop": {"rate_hz": 45.0},
    "reference": {"kind": "ellipse", "dx": 1.1, "dy": 1.2, "rx": 1.0, "ry": 1.0,
                  "center": [0.0, -0.2]},
}

# Table 2 and section 6: experimental steady state, (RMSE, SD).
TABLE_2 = {"z1": (0.160, 0.030), "z2": (0.209, 0.063), "z3": (1.3, 0.2), "vtilde": (0.052, 0.021)}
