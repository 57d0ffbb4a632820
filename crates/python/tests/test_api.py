"""The Python front against the CLI: same numbers from the same library calls."""

import csv
import json
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import finopt

ROOT = pathlib.Path(__file__).resolve().parents[3]


def finopt_cli(*args):
    """Runs the CLI and returns its stdout: the binary `FINOPT` names (scripts/test passes the one
    `cargo test` built, so nothing is built twice), else cargo's dev build through `cargo run`."""
    binary = os.environ.get("FINOPT")
    if binary and pathlib.Path(binary).is_file():
        command = [binary, *map(str, args)]
    else:
        command = ["cargo", "run", "--quiet", "--bin", "finopt", "--", *map(str, args)]
    return subprocess.run(command, cwd=ROOT, check=True, capture_output=True, text=True).stdout


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    return {name: body[:, k] for k, name in enumerate(header)}


@pytest.mark.parametrize("name", ["two_ray_paper", "eight_ray"])
def test_simulate_agrees_with_the_cli_csv(name, problems_dir, tmp_path):
    path = problems_dir / f"{name}.toml"
    out = tmp_path / "run.csv"
    finopt_cli("simulate", path, "--samples-per-period", 50, "--periods", 2, "--out", out)
    expected = read_csv(out)
    got = finopt.load(path).simulate(samples_per_period=50, periods=2)
    assert list(got) == list(expected), "the keys are the CSV columns, in order"
    for key, column in expected.items():
        assert isinstance(got[key], np.ndarray)
        scale = max(np.max(np.abs(column)), 1e-300)
        assert np.max(np.abs(got[key] - column)) <= 1e-12 * scale, key


@pytest.mark.parametrize("name", ["two_ray_paper", "two_ray_torque_robust", "eight_ray_fourier"])
def test_the_report_is_what_check_prints(name, problems_dir):
    path = problems_dir / f"{name}.toml"
    report = finopt.load(path).report()
    assert report.startswith(f"problem: {name} ({path})")
    assert report + "\n" == finopt_cli("check", path)


def test_a_results_gait_replays(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    result = finopt.optimize(problem, starts=1)
    run = problem.simulate(result["gait"], samples_per_period=problem_samples(result))
    assert np.mean(run["Fz_N"]) == pytest.approx(result["mean_thrust_N"], rel=1e-12)
    assert isinstance(result["history"]["objective"], np.ndarray)


def problem_samples(result):
    return result["samples_per_period"]


def test_optimize_matches_the_cli_to_the_last_digit(problems_dir, tmp_path):
    path = problems_dir / "two_ray_torque_limited.toml"
    out = tmp_path / "result.json"
    finopt_cli("optimize", path, "--seed", 3, "--out", out)
    expected = json.loads(out.read_text())
    got = finopt.optimize(finopt.load(path), seed=3)
    assert got["objective"] == expected["objective"]
    assert got["variables"] == expected["variables"]
    assert got["status"] == expected["status"]
    assert got["gait"] == expected["gait"]


def test_map_matches_the_cli_and_chains_into_evaluate(problems_dir, tmp_path):
    path = problems_dir / "two_ray_torque_limited.toml"
    out = tmp_path / "map.json"
    finopt_cli("map", path, "--points", 5, "--out", out)
    expected = json.loads(out.read_text())
    problem = finopt.load(path)
    got = finopt.map(problem, points=5)
    assert [p["demand_N"] for p in got["points"]] == [p["demand_N"] for p in expected["points"]]
    assert [p["gait"] for p in got["points"]] == [p["gait"] for p in expected["points"]]
    assert got["provenance"]["problem_sha256"] == expected["provenance"]["problem_sha256"]
    json.dumps(got)  # plain Python values throughout
    for point in got["points"]:
        values = problem.evaluate(point["gait"])
        assert abs(values["mean_thrust_N"] - point["demand_N"]) <= 1.1 * got["thrust_band_N"]
    forward = finopt.map(problem, points=3, thrust_fraction=(0.0, 1.0))
    assert forward["points"][0]["demand_N"] == 0.0
    peak = finopt.map(problem, points=3, thrust_fraction=(0.5, 1.0), minimize="peak-torque")
    assert peak["minimize"] == "peak-torque" and 0.0 < peak["points"][0]["torque_scale"] < 1.0
    with pytest.raises(ValueError, match="minimize"):
        finopt.map(problem, minimize="cheapest")
    with pytest.raises(ValueError, match="points"):
        finopt.map(problem, points=1)
    with pytest.raises(ValueError, match="thrust_n"):
        finopt.map(problem, thrust_n=(0.0, 50.0))


def test_a_schedule_from_a_map_matches_the_cli(problems_dir, tmp_path):
    path = problems_dir / "two_ray_torque_limited.toml"
    problem = finopt.load(path)
    thrust_map = finopt.map(problem, points=7)
    schedule = [(0.0, 0.3), (3.0, 0.3), (3.0, 0.7), (6.0, 0.7)]
    table = finopt.export(thrust_map, problem, schedule=schedule)
    assert table["demand_N"][0] == 0.3 and table["demand_N"][-1] == 0.0
    kinds = [t["kind"] for t in table["transitions"]]
    assert kinds == ["ramp-in", "step", "ramp-out"]
    assert all(t["settle_s"] is not None for t in table["transitions"])
    # The same through the CLI, from the map written to a file.
    map_file, demand, out = tmp_path / "map.json", tmp_path / "demand.csv", tmp_path / "table.csv"
    map_file.write_text(json.dumps(thrust_map))
    demand.write_text("t_s,thrust_N\n" + "".join(f"{t},{f}\n" for t, f in schedule))
    finopt_cli("export", "--map", map_file, "--schedule", demand, "--problem", path, "--out", out)
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(table["t_s"])
    assert [float(r["mean_thrust_N"]) for r in rows] == pytest.approx(list(table["mean_thrust_N"]), abs=1e-12)
    with pytest.raises(ValueError, match="outside the map"):
        finopt.export(thrust_map, problem, schedule=[(0.0, 0.3), (2.0, 9.0)])
    with pytest.raises(ValueError, match="has no rows"):
        finopt.export(thrust_map, problem, schedule=[])


def test_sampled_limits_give_the_sampled_optimum(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    sampled = finopt.optimize(problem, limits="sampled")
    continuous = finopt.optimize(problem)
    assert sampled["limits"] == "sampled" and continuous["limits"] == "continuous"
    # The sampled optimum gains thrust by exceeding the limit between samples.
    assert sampled["mean_thrust_N"] > continuous["mean_thrust_N"]
    assert not sampled["verification"]["feasible"] and continuous["verification"]["feasible"]
    with pytest.raises(ValueError, match="limits"):
        finopt.optimize(problem, limits="sometimes")


def test_the_progress_callback_can_stop_a_solve(problems_dir):
    problem = finopt.load(problems_dir / "eight_ray_fourier.toml")
    seen = []

    def progress(record):
        seen.append(record["iteration"])
        return len(seen) < 2

    result = finopt.optimize(problem, starts=1, progress=progress)
    assert result["status"] == "stopped"
    assert seen == [0, 1], "no iteration after the callback said stop"


def test_a_raising_callback_raises(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")

    def progress(record):
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback"):
        finopt.optimize(problem, starts=1, progress=progress)


def test_sweep_judges_the_limits(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    sweep = problem.sweep(np.arange(0, 181, 30.0), amplitude_deg=[30, 45, 60])
    assert list(sweep)[-2:] == ["feasible", "worst_margin"]
    assert np.array_equal(sweep["feasible"] == 1.0, sweep["worst_margin"] <= 1e-7)
    assert 0 < sweep["feasible"].sum() < len(sweep["feasible"])


def test_sweep_columns(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_paper.toml")
    sweep = problem.sweep(np.arange(0, 181, 30.0), amplitude_deg=[15, 30])
    assert sweep["phase_deg"].shape == (14,)
    assert list(sweep)[:5] == ["amplitude_deg", "frequency_hz", "phase_deg", "spacing_m", "mean_thrust_N"]
    # A standing wave (φ0 = 180°) has no mean thrust; travelling ones push forward.
    standing = sweep["phase_deg"] == 180.0
    assert np.all(np.abs(sweep["mean_thrust_N"][standing]) < 1e-9)
    assert np.all(sweep["mean_thrust_N"][(sweep["phase_deg"] > 0) & ~standing] > 0)


def test_long_calls_release_the_gil(problems_dir):
    """While one thread sweeps, another Python thread keeps running (deterministic: no timing
    threshold). With the GIL held during the sweep, the counter could not move at all."""
    problem = finopt.load(problems_dir / "eight_ray.toml")
    phases = np.linspace(1, 179, 2000)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.0005)

    counter = threading.Thread(target=count)
    counter.start()
    time.sleep(0.01)
    start = time.perf_counter()
    problem.sweep(phases, amplitude_deg=[20, 30, 40], samples_per_period=64)
    end = time.perf_counter()
    done.set()
    counter.join()
    during = [t for t in ticks if start < t < end]
    assert end - start > 0.05, "the sweep must be long enough to tell"
    assert len(during) >= 10, f"only {len(during)} ticks in {end - start:.3f} s: the GIL was held"


def test_two_threads_simulate_at_once(problems_dir):
    """Two threads simulating at once both finish with the same numbers as one alone."""
    problem = finopt.load(problems_dir / "eight_ray.toml")
    alone = problem.simulate(samples_per_period=2000, periods=5)
    results = [None, None]

    def work(k):
        results[k] = problem.simulate(samples_per_period=2000, periods=5)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for result in results:
        assert np.array_equal(result["Fz_N"], alone["Fz_N"])


def test_evaluate_is_the_cli_document(problems_dir, tmp_path):
    path = problems_dir / "two_ray_torque_limited.toml"
    gait = {"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
            "parameters": {"amplitude_deg": 44.8629, "phase_deg": 33.4613}}
    gait_file = tmp_path / "gait.json"
    gait_file.write_text(json.dumps(gait))
    out = tmp_path / "eval.json"
    finopt_cli("evaluate", path, "--gait", gait_file, "--json", out)
    expected = json.loads(out.read_text())
    # The CLI's file also records where it came from (version, commit, problem hash, command).
    assert expected.pop("provenance")["problem_sha256"]
    got = finopt.load(path).evaluate(gait)
    assert got == expected
    # The sampled optimum exceeds the torque limit between samples: not feasible at every instant.
    assert got["feasible"] is False and got["limit_mode"] == "continuous"


def test_export_refuses_an_aliasing_rate_unless_forced(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_paper.toml")
    gait = {"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
            "parameters": {"amplitude_deg": 30.0, "phase_deg": 60.0}}
    with pytest.raises(ValueError, match="rows per period"):
        finopt.export(gait, problem, rate_hz=3.0, periods=2, ramp_s=0.0)
    table = finopt.export(gait, problem, rate_hz=3.0, periods=2, ramp_s=0.0, force=True)
    assert len(table["t_s"]) == 3


def test_export_checks_every_instant(problems_dir, tmp_path):
    path = problems_dir / "two_ray_torque_limited.toml"
    problem = finopt.load(path)
    result = finopt.optimize(problem)
    table = finopt.export(result, problem, rate_hz=100, periods=2, ramp_s=1.0)
    out = tmp_path / "rig.csv"
    result_file = tmp_path / "result.json"
    result_file.write_text(json.dumps({"gait": result["gait"]}))
    finopt_cli("export", result_file, "--problem", path, "--periods", 2, "--ramp-s", 1.0, "--out", out)
    expected = read_csv(out)
    assert list(table) == list(expected)
    for key, column in expected.items():
        assert np.allclose(table[key], column, rtol=0, atol=1e-5 * max(1.0, np.max(np.abs(column)))), key
    servo = finopt.export(result, problem, units="servo", periods=1)
    assert servo["q1_counts"].dtype == np.int64
    sampled = dict(result["gait"], parameters={"amplitude_deg": 44.8629, "phase_deg": 33.4613})
    with pytest.raises(ValueError, match="torque"):
        finopt.export(sampled, problem, rate_hz=128)


def test_an_uncertainty_box_holds_through_optimize_and_export(problems_dir):
    robust = finopt.load(problems_dir / "two_ray_torque_robust.toml")
    result = finopt.optimize(robust, starts=2)
    assert result["status"] == "converged" and result["verification"]["feasible"]
    assert 0.75 < result["mean_thrust_N"] < 0.85
    torque = result["constraint_margins"][0]
    assert torque["kind"] == "torque" and set(torque["at_coefficients"]) == {
        "drag_coefficient", "added_mass_coefficient", "viscous_friction_nm_s_rad", "coulomb_friction_nm"}
    assert "t_s" in finopt.export(result, robust, rate_hz=200, periods=1, ramp_s=0.0)
    nominal = dict(result["gait"], parameters={"amplitude_deg": 43.1746, "phase_deg": 35.2117})
    with pytest.raises(ValueError, match=r"\[uncertainty\]"):
        finopt.export(nominal, robust, rate_hz=200, periods=1, ramp_s=0.0)


def test_a_result_carries_its_certificate(problems_dir):
    result = finopt.optimize(finopt.load(problems_dir / "two_ray_torque_limited.toml"), starts=1)
    certificate = result["certificate"]
    assert certificate["method"] == "sampled-relaxation"
    assert certificate["relaxation_samples_per_period"] == 8 * result["samples_per_period"]
    assert certificate["relaxation_objective"] >= certificate["objective_at_relaxation_samples"]
    # The relaxation at 512 samples is within a hundredth of the 64-sample one's 0.186 % here.
    assert 0.0 <= certificate["gap_relative"] < 2e-5


def test_calibrate_matches_the_cli_to_the_last_digit(cfd_dir, tmp_path):
    problem_path = cfd_dir / "cfd_openfoam_phi0.toml"
    series = cfd_dir / "openfoam_two_ray_phi0.csv"
    report = finopt.calibrate(finopt.load(problem_path), [series])
    assert [c["key"] for c in report["coefficients"]] == ["drag_coefficient", "added_mass_coefficient"]
    heave = report["datasets"][0]["series"][0]
    assert heave["column"] == "Fx_heave_N" and heave["after"]["nrmse_percent"] <= 13.0
    out, json_out = tmp_path / "cal.toml", tmp_path / "cal.json"
    finopt_cli("calibrate", problem_path, series, "--out", out, "--json", json_out)
    expected = json.loads(json_out.read_text())
    same = json.loads(json.dumps(report))  # intervals come as tuples; JSON has lists
    assert same["coefficients"] == expected["coefficients"]
    assert same["datasets"] == expected["datasets"]
    with pytest.raises(ValueError, match="unknown coefficient"):
        finopt.calibrate(finopt.load(problem_path), [series], fit=["drag"])
    with pytest.raises(ValueError, match="cannot read"):
        finopt.calibrate(finopt.load(problem_path), [tmp_path / "missing.csv"])


def test_export_refuses_a_result_of_another_problem(problems_dir):
    result = finopt.optimize(finopt.load(problems_dir / "two_ray_torque_limited.toml"), starts=1)
    other = finopt.load(problems_dir / "two_ray_efficiency.toml")
    with pytest.raises(ValueError, match="computed for another problem file"):
        finopt.export(result, other)
    assert "t_s" in finopt.export(result, other, force=True)
    broken = dict(result, provenance=dict(result["provenance"], problem_sha256="é"))
    with pytest.raises(ValueError, match="problem_sha256"):
        finopt.export(broken, finopt.load(problems_dir / "two_ray_torque_limited.toml"))


def test_a_deeply_nested_gait_is_refused_not_a_crash(problems_dir):
    # In a subprocess: a crash of the converter would kill the interpreter, not fail the test.
    code = """
import finopt
deep = 1.0
for _ in range(20000):
    deep = [deep]
gait = {"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
        "parameters": {"amplitude_deg": deep, "phase_deg": 30.0}}
try:
    finopt.gait(gait)
except ValueError as e:
    print("refused:", e)
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "refused: gait.parameters.amplitude_deg[…]: nested deeper than 32 levels" in run.stdout


def test_numpy_scalars_are_gait_values_and_nan_is_refused(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    plain = {"family": "traveling-sine", "ray_count": np.int64(2), "frequency_hz": 2.0,
             "parameters": {"amplitude_deg": 40.0, "phase_deg": 35.0}}
    numpy = dict(plain, frequency_hz=np.float64(2.0),
                 parameters={"amplitude_deg": np.float32(40.0), "phase_deg": np.array(35.0)})
    assert problem.evaluate(numpy)["objective"] == problem.evaluate(plain)["objective"]
    nan = dict(plain, parameters={"amplitude_deg": np.float32("nan"), "phase_deg": 35.0})
    with pytest.raises(ValueError, match=r"gait\.parameters\.amplitude_deg: must be a finite number \(got NaN\)"):
        problem.evaluate(nan)
    with pytest.raises(ValueError, match="unsupported type object"):
        problem.evaluate(dict(plain, parameters={"amplitude_deg": object(), "phase_deg": 35.0}))


def test_a_gait_that_does_no_work_has_no_thrust_per_power(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_efficiency.toml")
    still = {"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
             "parameters": {"amplitude_deg": 0.0, "phase_deg": 35.0}}
    with pytest.raises(ValueError, match="thrust per power is undefined for this gait"):
        problem.evaluate(still)


def test_evaluate_bounds_its_samples_before_allocating(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    gait = problem.default_gait()
    with pytest.raises(ValueError, match="samples_per_period: at most"):
        problem.evaluate(gait, samples_per_period=2_000_000_000)
    with pytest.raises(ValueError, match="samples_per_period: must be"):
        problem.evaluate(gait, samples_per_period=0)


def test_progress_sees_every_start_and_numpy_false_stops(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    seen = []

    def progress(record):
        seen.append(record["start"])

    result = finopt.optimize(problem, starts=3, progress=progress)
    assert sorted(set(seen)) == [0, 1, 2] and result["status"] == "converged"
    calls = []

    def stop_at_once(record):
        calls.append(record)
        return np.False_

    stopped = finopt.optimize(problem, starts=1, progress=stop_at_once)
    assert stopped["status"] == "stopped" and len(calls) == 1


@pytest.mark.parametrize(
    "call",
    [
        'finopt.optimize(finopt.load(SIXTEEN), starts=4)',
        'finopt.load(TWO).simulate(samples_per_period=100000, periods=100)',
        'finopt.load(TWO).sweep(list(range(0, 180)), amplitude_deg=[float(a) for a in range(1, 60)], samples_per_period=512)',
        # A grid level is seconds of evaluations here (every vertex of the uncertainty box).
        'finopt.optimize(finopt.load(ROBUST), solver="grid")',
        'finopt.load(SIXTEEN).evaluate(finopt.load(SIXTEEN).default_gait(), samples_per_period=100000)',
    ],
)
def test_ctrl_c_raises_keyboard_interrupt_within_a_moment(problems_dir, call):
    code = f"""
import os, signal, threading, time
import finopt
SIXTEEN = {str(problems_dir / "sixteen_ray_wave_shape.toml")!r}
TWO = {str(problems_dir / "two_ray_torque_limited.toml")!r}
ROBUST = {str(problems_dir / "two_ray_torque_robust.toml")!r}
sent = []
def interrupt():
    time.sleep(0.5)
    sent.append(time.monotonic())
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=interrupt).start()
try:
    {call}
    print("finished without interruption")
except KeyboardInterrupt:
    print("interrupted after", time.monotonic() - sent[0])
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("interrupted after"), run.stdout + run.stderr
    assert float(run.stdout.split()[-1]) < 1.0, run.stdout


@pytest.mark.parametrize("schedule", [False, True])
def test_ctrl_c_stops_an_export_within_a_moment(problems_dir, tmp_path, schedule):
    # Under an uncertainty box every row's torques are recomputed at every vertex: these exports
    # take many seconds (a 600,000-row table, or a 20 s schedule at 20 kHz), far longer than
    # the moment after the interrupt within which KeyboardInterrupt must come, with no table.
    robust = problems_dir / "two_ray_torque_robust.toml"
    if schedule:
        map_file = tmp_path / "map.json"
        map_file.write_text(finopt.to_json(finopt.map(finopt.load(robust), points=5)))
        call = ("finopt.export(json.loads(open(MAP).read()), ROBUST, rate_hz=20000, "
                "schedule=[(0.0, 0.3), (10.0, 0.3), (10.0, 0.6), (20.0, 0.6)])")
    else:
        map_file = None
        call = "finopt.export(GAIT, ROBUST, rate_hz=20000, periods=50)"
    code = f"""
import json, os, signal, threading, time
import finopt
ROBUST = finopt.load({str(robust)!r})
MAP = {str(map_file)!r}
GAIT = {{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
        "parameters": {{"amplitude_deg": 30.0, "phase_deg": 40.0}}}}
sent = []
table = None
def interrupt():
    time.sleep(0.5)
    sent.append(time.monotonic())
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=interrupt).start()
try:
    table = {call}
    print("finished without interruption")
except KeyboardInterrupt:
    print("interrupted after", time.monotonic() - sent[0])
assert table is None
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("interrupted after"), run.stdout + run.stderr
    assert float(run.stdout.split()[-1]) < 1.0, run.stdout


def _two_ray_and_a_gait(problems_dir):
    """The main job's problem and a traveling sine of it, for the argument tests."""
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    gait = {
        "family": "traveling-sine",
        "ray_count": 2,
        "frequency_hz": 2.0,
        "parameters": {"amplitude_deg": 30.0, "phase_deg": 40.0},
    }
    return problem, gait


@pytest.mark.parametrize(
    "call, key",
    [
        ("finopt.optimize(problem, seed=-1)", "seed"),
        ("finopt.optimize(problem, starts=-1)", "starts"),
        ("finopt.optimize(problem, max_evaluations=2**64)", "max_evaluations"),
        ("finopt.map(problem, points=-1)", "points"),
        ("problem.simulate(samples_per_period=-5)", "samples_per_period"),
        ("problem.simulate(samples_per_period=64.0)", "samples_per_period"),
        ("problem.simulate(periods=True)", "periods"),
        ("problem.evaluate(problem_gait, samples_per_period=-1)", "samples_per_period"),
        ("problem.sweep([10**400])", "phase_deg"),
        ("problem.sweep('0:180:1')", "phase_deg"),
        ("problem.sweep([30.0], spacing_m=[])", "spacing_m"),
        ("problem.sweep([30.0], amplitude_deg=[1e6])", "amplitude_deg"),
        ("finopt.map(problem, thrust_n=(1.0,))", "thrust_n"),
        ("finopt.export(problem_gait, problem, periods=-1)", "periods"),
        ("finopt.export(problem_gait, problem, schedule=[(0.0, 1.0, 2.0)])", "schedule"),
        ("problem.simulate(amplitude_deg='30')", "amplitude_deg"),
        ("problem.simulate(frequency_hz=float('nan'))", "frequency_hz"),
        ("finopt.export(problem_gait, problem, force=1)", "force"),
        ("finopt.export(problem_gait, problem, rate_hz='fast')", "rate_hz"),
        ("finopt.optimize(problem, contained_start=None)", "contained_start"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_them(problems_dir, call, key):
    problem, problem_gait = _two_ray_and_a_gait(problems_dir)
    with pytest.raises(ValueError, match=key):
        eval(call)


def test_numpy_arrays_and_scalars_are_accepted_as_arguments(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    swept = problem.sweep(np.array([0.0, 45.0]), amplitude_deg=np.float32(30.0), samples_per_period=np.int64(32))
    plain = problem.sweep([0.0, 45.0], amplitude_deg=[30.0], samples_per_period=32)
    assert np.array_equal(swept["mean_thrust_N"], plain["mean_thrust_N"])


def test_a_result_goes_to_json_as_the_cli_writes_it(problems_dir):
    result = finopt.optimize(finopt.load(problems_dir / "two_ray_torque_limited.toml"), max_evaluations=400)
    text = finopt.to_json(result)
    back = json.loads(text)
    assert back["history"]["objective"] == pytest.approx(list(result["history"]["objective"]), rel=0, abs=0)
    assert all(isinstance(i, int) for i in back["history"]["iteration"])
    assert back["provenance"]["problem_sha256"] == result["provenance"]["problem_sha256"]


@pytest.mark.parametrize(
    "call, message",
    [
        ("finopt.optimize(problem, solver=5)",
         "solver: must be a string, one of sqp, lbfgs-al, nelder-mead, pso, grid (got int 5)"),
        ("finopt.optimize(problem, solver='magic')",
         'solver: must be one of sqp, lbfgs-al, nelder-mead, pso, grid (got "magic")'),
        ("finopt.optimize(problem, limits=None)",
         "limits: must be a string, one of continuous, sampled (got NoneType None)"),
        ("finopt.map(problem, minimize=1.5)", "minimize: must be a string, one of mean-power, peak-torque (got float 1.5)"),
        ("finopt.map(problem, solver=['sqp'])", "solver: must be a string, one of sqp, lbfgs-al, nelder-mead, pso, grid (got list ['sqp'])"),
        ("finopt.export(problem_gait, problem, units=3)", "units: must be a string, one of rad, deg, servo (got int 3)"),
        ("finopt.export(problem_gait, problem, units='degrees')", 'units: must be one of rad, deg, servo (got "degrees")'),
        ("finopt.loads(5)", "text: must be a string (got int 5)"),
        ("finopt.loads('', name=b'x')", "name: must be a string (got bytes b'x')"),
        ("finopt.load(5)", "path: must be a path, a str or os.PathLike (got int 5)"),
        ("finopt.calibrate(problem, 5)", "data: must be a list of paths"),
        ("finopt.calibrate(problem, [None])", "data[0]: must be a path, a str or os.PathLike (got NoneType None)"),
        ("finopt.calibrate(problem, ['x.csv'], fit=[3])", "fit[0]: must be a string, one of drag_coefficient, "),
        ("finopt.calibrate(problem, ['x.csv'], fit='drag')", "unknown coefficient"),
        ("finopt.calibrate(problem, ['x.csv'], fit=7)", "fit: must be a list of strings"),
        ("finopt.calibrate(problem, ['x.csv'], lag=[0.1])", 'lag: must be "auto" or a number of seconds (got list [0.1])'),
    ],
)
def test_string_arguments_of_another_type_raise_value_errors_naming_them(problems_dir, call, message):
    problem, problem_gait = _two_ray_and_a_gait(problems_dir)
    with pytest.raises(ValueError) as error:
        eval(call)
    assert message in str(error.value)


def test_string_arguments_take_str_subclasses_paths_and_lags_in_seconds(problems_dir, cfd_dir):
    problem, problem_gait = _two_ray_and_a_gait(problems_dir)
    assert finopt.load(str(problems_dir / "two_ray_torque_limited.toml")).name == problem.name
    assert "t_s" in finopt.export(problem_gait, problem, units=np.str_("deg"), periods=1, ramp_s=0.0)
    # A lag in seconds may be a number: the same as its text (a file that cannot be read is
    # refused after the arguments are read).
    for lag in [0.05, "0.05", 0]:
        with pytest.raises(ValueError, match="cannot read"):
            finopt.calibrate(problem, [cfd_dir / "missing.csv"], fit="drag_coefficient", lag=lag)


def test_a_progress_value_without_a_truth_raises(problems_dir):
    problem = finopt.load(problems_dir / "two_ray_torque_limited.toml")
    with pytest.raises(ValueError, match="truth value"):
        finopt.optimize(problem, starts=1, progress=lambda record: np.array([1, 2]))
