"""finopt: robotic undulatory fins from Python.

The two-ray-unit fin model (rigid rays, elastic membrane, quasi-steady drag), gait optimization
within servo torque, speed and angle limits, and servo trajectories for the rig. NumPy arrays in
and out; units are in every key (``_rad``, ``_N``, ``_Nm``, ``_hz``).

>>> import finopt
>>> problem = finopt.load("problems/two_ray_torque_limited.toml")
>>> problem.ray_count
2
"""

import json as _json

from ._finopt import GaitError, Problem, ProblemError, __version__, calibrate, export, gait, load, loads, map, optimize


def to_json(document, **dumps_arguments):
    """The JSON text of a finopt document (a result, map, evaluation, export dict): NumPy arrays
    as lists and NumPy scalars as numbers, as the CLI writes them; ``dumps_arguments`` go to
    ``json.dumps`` (e.g. ``indent=2``)."""

    def plain(value):
        if hasattr(value, "tolist"):
            return value.tolist()
        raise TypeError(f"{type(value).__name__} is not part of a finopt document")

    return _json.dumps(document, default=plain, allow_nan=False, **dumps_arguments)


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
    "to_json",
]
