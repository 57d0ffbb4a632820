"""finopt: robotic undulatory fins from Python.

The two-ray-unit fin model (rigid rays, elastic membrane, quasi-steady drag), gait optimization
within servo torque, speed and angle limits, and servo trajectories for the rig. NumPy arrays in
and out; units are in every key (``_rad``, ``_N``, ``_Nm``, ``_hz``).

>>> import finopt
>>> problem = finopt.load("problems/two_ray_torque_limited.toml")
>>> problem.ray_count
2
"""

from ._finopt import GaitError, Problem, ProblemError, __version__, calibrate, export, gait, load, loads, map, optimize

__all__ = [
    "GaitError",
    "Problem",
    "ProblemError",
    "__version__",
    "calibrate",
    "export",
    "gait",
    "load",
    "loads",
    "map",
    "optimize",
]
