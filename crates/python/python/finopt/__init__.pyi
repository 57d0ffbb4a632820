"""Type stubs of finopt (the Rust extension finopt._finopt). Units are in every key and name."""

from os import PathLike
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

GaitDict = Mapping[str, Any]
"""A gait in the gait JSON schema: family, ray_count, frequency_hz, (harmonics, offset),
parameters (degrees); or a result dict with a "gait" entry."""

class ProblemError(ValueError):
    """A problem file is malformed or non-physical; the message names the key."""

class GaitError(ValueError):
    """A gait dict does not match the gait schema or the problem; the message names the key."""

class Problem:
    """A validated problem: the fin, its limits, a default gait and an optimization."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def ray_count(self) -> int: ...
    def report(self) -> str:
        """What the problem describes, as `finopt check` prints it (the fin, the limits, the
        variables and constraint rows, the start point's objective and worst margins)."""
    @property
    def variable_names(self) -> list[str]:
        """The [optimize] variables, with units (amplitude_deg, ray3.b2_deg, frequency_hz, …)."""
    def default_gait(self) -> Optional[dict[str, Any]]:
        """The [optimize] start point, else the [gait] section, as a gait dict."""
    def simulate(
        self,
        gait: Optional[GaitDict] = None,
        *,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_deg: Optional[float] = None,
        samples_per_period: int = 100,
        periods: int = 1,
    ) -> dict[str, npt.NDArray[np.float64]]:
        """Clamped inverse dynamics at t_j = j/(M f); keys are the CSV columns of
        `finopt simulate` (t_s, q1_rad…, qd1_rad_s…, Fx_N, Fy_N, Fz_N, tau1_Nm…, tau1_hydro_Nm…,
        tau1_membrane_Nm…, tau1_rigid_Nm…)."""
    def sweep(
        self,
        phase_deg: Sequence[float],
        amplitude_deg: Optional[Sequence[float]] = None,
        frequency_hz: Optional[Sequence[float]] = None,
        spacing_m: Optional[Sequence[float]] = None,
        samples_per_period: int = 64,
    ) -> dict[str, npt.NDArray[np.float64]]:
        """Mean thrust (N) and peak forces (N) and torques (N m) of every traveling sine of the
        grid; keys are the CSV columns of `finopt sweep` (with `feasible`, 1 or 0, and
        `worst_margin` when the problem has limits, judged at every instant)."""
    def evaluate(self, gait: GaitDict, samples_per_period: Optional[int] = None) -> dict[str, Any]:
        """The objective, means, peaks and every constraint kind's worst margin: the document of
        `finopt evaluate --json`."""

def load(path: Union[str, PathLike[str]]) -> Problem:
    """Reads, parses and validates a problem file (TOML)."""

def loads(text: str, name: str = "problem") -> Problem:
    """Parses and validates problem text (TOML)."""

def gait(value: GaitDict) -> dict[str, Any]:
    """Validates a gait dict and returns it in canonical form."""

def optimize(
    problem: Problem,
    *,
    solver: str = "sqp",
    starts: Optional[int] = None,
    seed: int = 0,
    start: Optional[GaitDict] = None,
    limits: str = "continuous",
    max_evaluations: Optional[int] = None,
    progress: Optional[Callable[[dict[str, Any]], Optional[bool]]] = None,
    contained_start: bool = True,
) -> dict[str, Any]:
    """Maximizes the problem's objective within its limits; the RESULT.json document, its
    history as NumPy arrays. `progress` gets each iteration's record; returning False stops.
    `contained_start=False` skips solving the contained traveling sine first."""

def map(
    problem: Problem,
    *,
    points: int = 21,
    thrust_n: Optional[tuple[float, float]] = None,
    thrust_fraction: Optional[tuple[float, float]] = None,
    minimize: str = "mean-power",
    solver: str = "sqp",
    starts: Optional[int] = None,
    seed: int = 0,
    max_evaluations: Optional[int] = None,
) -> dict[str, Any]:
    """The least-power gait for every demanded mean thrust, forward and reverse, within the
    limits at every instant; the MAP.json document (`forward`, `reverse`, `points`, ...)."""

def calibrate(
    problem: Problem,
    data: Sequence[Union[str, PathLike[str]]],
    *,
    fit: list[str] = ["drag_coefficient", "added_mass_coefficient"],
    lag: Union[str, float] = "auto",
    gait: Optional[GaitDict] = None,
    cutoff_hz: float = 10.0,
    order: int = 4,
    torque_constant_nm_per_a: Optional[float] = None,
) -> dict[str, Any]:
    """Fits the model's coefficients to data files, as `finopt calibrate`; the report as a dict."""

def export(
    result_or_gait: GaitDict,
    problem: Problem,
    *,
    rate_hz: float = 100.0,
    periods: int = 10,
    ramp_s: float = 2.5,
    units: str = "rad",
    force: bool = False,
    schedule: Optional[list[tuple[float, float]]] = None,
    transition_s: float = 0.5,
    max_transition_s: float = 10.0,
) -> dict[str, Any]:
    """A servo joint table (columns of `finopt export`), every instant checked against the
    problem's limits; a rate below 10 rows per gait period is refused unless `force`. With
    `schedule` ((t_s, thrust_N) rows), `result_or_gait` is a map and the table follows the
    demand (also `demand_N`, `mean_thrust_N` and `transitions`)."""

def to_json(document: dict[str, Any], **dumps_arguments: Any) -> str:
    """The JSON text of a finopt document, NumPy arrays as lists, as the CLI writes it."""
