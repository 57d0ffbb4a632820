"""Loading problems and validating gaits from Python."""

import pytest

import finopt


def test_load_and_loads_agree(problems_dir):
    path = problems_dir / "two_ray_torque_limited.toml"
    problem = finopt.load(path)
    assert problem.ray_count == 2
    assert problem.name == "two_ray_torque_limited"
    again = finopt.loads(path.read_text(), name="x")
    assert again.name == problem.name  # the file names itself
    assert problem.variable_names == ["amplitude_deg", "phase_deg"]


def test_bad_files_raise_problem_error_naming_the_key(problems_dir):
    text = (problems_dir / "two_ray_paper.toml").read_text()
    with pytest.raises(finopt.ProblemError, match=r"membrane\.spacing_m") as info:
        finopt.loads(text.replace("spacing_m = 0.08", "spacing_m = -0.08"))
    assert isinstance(info.value, ValueError)
    with pytest.raises(finopt.ProblemError, match=r"fin\.ray_count"):
        finopt.loads(text.replace("ray_count = 2", 'ray_count = "2"'))
    with pytest.raises(finopt.ProblemError, match="cannot read"):
        finopt.load(problems_dir / "no_such_file.toml")


def test_gaits_are_plain_dicts():
    gait = finopt.gait(
        {"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2, "parameters": {"amplitude_deg": 30, "phase_deg": 60}}
    )
    assert gait["parameters"] == {"amplitude_deg": 30.0, "phase_deg": 60.0}
    assert finopt.gait({"objective": 1.0, "gait": gait}) == gait
    with pytest.raises(finopt.GaitError, match=r"parameters\.phase_deg"):
        finopt.gait({"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2, "parameters": {"amplitude_deg": 30}})
    with pytest.raises(finopt.GaitError, match="frequency_hz"):
        finopt.gait({"family": "traveling-sine", "ray_count": 2, "frequency_hz": -1, "parameters": {"amplitude_deg": 30, "phase_deg": 1}})
