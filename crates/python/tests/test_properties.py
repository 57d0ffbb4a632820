"""Property tests of the Python front (hypothesis, a fixed number of examples): any Python
value where a gait or a gait value is expected gives a gait or a ValueError (GaitError), never
another exception or a crash; NumPy scalars and arrays of every dtype and shape, NaN, infinities,
huge integers and deep nesting included. Everything accepted holds only finite values."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import finopt

from conftest import ROOT

SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**80), max_value=2**80),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    hnp.from_dtype(np.dtype("float32")),
    hnp.from_dtype(np.dtype("int64")),
    hnp.from_dtype(np.dtype("uint8")),
    hnp.from_dtype(np.dtype("bool")),
    hnp.arrays(
        st.sampled_from([np.float64, np.float32, np.int32, np.bool_, np.complex128]),
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=3),
    ),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.tuples(inner, inner),
        st.dictionaries(st.text(max_size=12), inner, max_size=4),
    ),
    max_leaves=12,
)


def gait_with(amplitude, phase):
    return {"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
            "parameters": {"amplitude_deg": amplitude, "phase_deg": phase}}


def accepted_or_refused(candidate):
    try:
        gait = finopt.gait(candidate)
    except ValueError:
        return None
    assert all(math.isfinite(v) for v in gait["parameters"].values())
    assert math.isfinite(gait["frequency_hz"]) and gait["frequency_hz"] > 0
    return gait


@SETTINGS
@given(values)
def test_any_value_as_a_gait_is_a_gait_or_a_value_error(value):
    accepted_or_refused(value)


@SETTINGS
@given(values, values)
def test_any_value_as_a_gait_parameter_is_a_gait_or_a_value_error(amplitude, phase):
    accepted_or_refused(gait_with(amplitude, phase))


@SETTINGS
@given(st.one_of(st.floats(), hnp.from_dtype(np.dtype("float32")), st.integers(-(2**70), 2**70)))
def test_numbers_of_any_kind_evaluate_or_are_refused(amplitude):
    problem = finopt.load(ROOT / "problems" / "two_ray_torque_limited.toml")
    try:
        report = problem.evaluate(gait_with(amplitude, 35.0), samples_per_period=8)
    except ValueError:
        return
    assert math.isfinite(report["objective"])
