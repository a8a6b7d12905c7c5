"""A first design file: every section and key written out with its default, unit and
meaning, for one reference kind (`hovercraft-codegen init`). The vehicle and limits are the
paper's (section 6); the gains carry Theorem 3's certificate and fly every scenario of the
paper's ellipse."""

from __future__ import annotations

from pathlib import Path

from .design import REFERENCE_KINDS, check_argument, one_of
from .errors import OutputError
from .outputs import output_files

__all__ = ["starter_design", "write_starter", "REFERENCE_KINDS"]

HEAD = """\
# A design of hovercraft_codegen: the vehicle, the controller's and the observers' gains,
# the loop, the actuator limits, the reference and the flights to simulate.
# Check it with `hovercraft-codegen verify {name}`; every key is documented with its range
# in the design-file reference (README: "Exit codes, input ranges, outputs").

[vehicle]
mass = 0.5                 # kg
inertia = 0.008            # kg m^2, about the vertical axis

[controller]               # the backstepping law (14) of the paper
k1 = 0.388                 # gain of z1 (position error)
k2 = 0.597                 # gain of z2 (velocity error)
k3 = 2.395                 # gain of z3 (yaw-rate error)
delta = [-0.15, 0.0]       # m, the body-frame point that tracks p_d (delta_1 must not be 0)

[observer]                 # the extended-state observers (6)-(7)
sigma_v = 29.66            # 1/s, bandwidth of the velocity and f_v observer
sigma_omega = 5.0          # 1/s, bandwidth of the yaw-rate and f_omega observer
zeta_v = 0.333             # shape of the velocity observer's poles, in (0, 9): Hurwitz (Theorem 2)
zeta_omega = 0.749         # of the yaw-rate observer

[disturbance_bounds]       # bounds on the disturbances' derivatives (Theorems 2-3)
fv_dot = 0.0               # m/s^3, bound on |d f_v / dt|
fomega_dot = 0.0           # rad/s^3, bound on |d f_omega / dt|

[loop]
rate_hz = 45.0             # Hz, the control loop (the paper's radio link)
discretisation = "exact"   # the sampled observer: "exact" (zero-order hold) or "euler"
max_coast = 22             # ticks coasting on the prediction without a measurement, then the safe command
innovation_gate = 0.15     # m: a measured position this far from the estimate is refused (0: no gate)

[limits]                   # actuator limits; the command is clipped to them
thrust_min = -2.0          # N (default: no limit)
thrust_max = 2.0           # N
torque_max = 0.2           # N m, |tau| at most this

"""

REFERENCES = {
    "ellipse": """\
[reference]
kind = "ellipse"           # p_d = (dx cos(rx t), dy sin(ry t)) + center
dx = 1.1                   # m, amplitude along x
dy = 1.2                   # m, amplitude along y
rx = 1.0                   # rad/s, angular rate of the x component
ry = 1.0                   # rad/s, angular rate of the y component
center = [0.0, -0.2]       # m
""",
    "point": """\
[reference]
kind = "point"             # hover at a point
position = [0.0, 0.0]      # m
""",
    "lissajous": """\
[reference]
kind = "lissajous"         # p_d = (ax sin(wx t + phx), ay sin(wy t + phy)) + center
amplitude = [1.2, 0.8]     # m
frequency = [0.5, 1.0]     # rad/s: 1:2 is a figure-eight
phase = [0.0, 0.0]         # rad (default 0)
center = [0.0, 0.0]        # m (default 0)
""",
    "expression": """\
[reference]
kind = "expression"        # x(t), y(t) in t: numbers, pi, + - * / ^,
                           # sin cos tan exp log sqrt tanh atan sinh cosh
x = "cos(0.4*t) * (1 + 0.3*cos(1.2*t))"   # m
y = "sin(0.4*t) * (1 + 0.3*cos(1.2*t))"   # m
""",
    "waypoints": """\
[reference]
kind = "waypoints"         # degree-7 pieces through the points, minimising the squared snap
points = [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5], [0.0, 1.5]]  # m
speed = 0.3                # m/s along the legs (or times = [...], s, at each point)
closed = true              # a loop back to the first point (false: at rest at both ends)
stop = [true, true, true, true]  # rest at each point (velocity, acceleration, jerk zero)
""",
}

TAIL = """
[simulation]
duration = 400.0           # s of each flight
steady_from = 100.0        # s, statistics and verdicts over [steady_from, duration]
substeps = 8               # RK4 steps of the plant per control period
seed = 1                   # of the noise and the Monte Carlo draws
max_saturated_fraction = 0.01  # of the steady ticks a passing flight may clip

[tuning]                   # how `hovercraft-codegen tune` searches gains
budget = 500               # candidates evaluated
objective = "tracking"     # the winner: "tracking" (lowest RMSE), "bound", or "balanced"
scenarios = ["nominal", "experiment"]  # flown for each candidate (worst RMSE counts)
noise_seeds = 3            # seeds a noisy scenario's RMSE is averaged over
min_delay_margin = 2       # samples of measurement delay the winner must stand
max_rate_fraction = 0.5    # of rate_hz: the winner's lowest stable rate, at most
checks = 24                # candidates given the sampled-loop certificate, at most
k1 = [0.2, 10.0]           # the searched box of each gain, [low, high]
k2 = [0.2, 20.0]           # (gains: as in [controller])
k3 = [0.5, 200.0]
sigma_v = [5.0, 150.0]     # 1/s
sigma_omega = [5.0, 150.0] # 1/s
zeta_v = [0.002, 8.5]      # (inside (0, 9): Hurwitz)
zeta_omega = [0.002, 8.5]

[scenario.nominal]         # no disturbance, exact measurements

[scenario.experiment]      # what the paper's section 6 suggests
disturbance = "sinusoidal" # none, constant, sinusoidal or random
fv = [0.1, 0.1]            # m/s^2, amplitude of f_v
fomega = 0.0               # rad/s^2, amplitude of f_omega
frequency = 1.0            # rad/s of the sinusoids
fv_bias = [0.0, 0.0]       # m/s^2, constant part of f_v
fomega_bias = -0.5         # rad/s^2, constant part of f_omega
noise_p = 0.001            # m, standard deviation of the position measurement
noise_psi = 0.005          # rad, of the heading
noise_omega = 0.02         # rad/s, of the yaw rate
delay = 1                  # samples of measurement delay
p_offset = [0.0, 0.0]      # m, initial position off p_d(0)
psi0 = 0.0                 # rad, initial heading
v0 = [0.0, 0.0]            # m/s, initial velocity
omega0 = 0.0               # rad/s, initial yaw rate
mass = 0.5                 # kg, of the true plant (default: [vehicle] mass)
inertia = 0.008            # kg m^2, of the true plant (default: [vehicle] inertia)
loss = 0.0                 # probability that a measurement is lost on the radio link
loss_burst = 1.0           # ticks, mean length of a burst of losses (Gilbert-Elliott)
outliers = 0.0             # probability per tick of a position outlier
outlier_m = 0.0            # m, the outliers' size
heading_flip = 0.0         # probability per tick of a marker swap, psi + pi
actuator_lag = [0.0, 0.0]  # s, first-order time constants of T and tau
jitter = 0.0               # s, width of the sample time's spread about its tick
"""

SHORT_FLIGHTS = {"expression", "lissajous", "waypoints"}  # 60 s is enough to see them settle


def starter_design(kind: str = "ellipse", name: str = "design.toml") -> str:
    """The text of a complete, commented design file with a reference of `kind`."""
    check_argument("reference", kind, one_of(*REFERENCE_KINDS))
    tail = TAIL
    if kind in SHORT_FLIGHTS:
        tail = tail.replace("duration = 400.0           # s of each flight",
                            "duration = 60.0            # s of each flight") \
            .replace("steady_from = 100.0        #", "steady_from = 30.0         #")
    return HEAD.format(name=name) + REFERENCES[kind] + tail


def write_starter(path: str | Path, kind: str = "ellipse", *, force: bool = False) -> Path:
    """Write `starter_design(kind)` to `path` (atomically); an existing file is replaced
    only with `force`."""
    path = Path(path)
    text = starter_design(kind, path.name)
    if path.exists() and not force:
        raise OutputError(f"{path}: exists; not replaced", path=path, forcible=True)
    with output_files([path]) as (temporary,):
        temporary.write_text(text, encoding="utf-8")
    return path
