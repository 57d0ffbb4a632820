"""finopt's Python front against the Rust library and the CLI, side by side in one run.

    python crates/python/bench/bench.py        (from the repository root, finopt installed)

1. Python-call overhead of an 8-ray, 64-sample simulate: `Problem.simulate` (arguments, gait
   resolution, NumPy arrays) against the same library work timed inside Rust.
2. A 9,955-gait sweep (two_ray_paper, φ0 = 0..180°, A = 10..64°, M = 64) from Python against
   `finopt sweep` (release build, CSV written).
"""

import pathlib
import subprocess
import tempfile
import time

import numpy as np

import finopt

ROOT = pathlib.Path(__file__).resolve().parents[3]


def best_of(function, repeats, rounds=7):
    """Smallest mean time of `rounds` rounds of `repeats` calls, s."""
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeats):
            function()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best


def main():
    eight = finopt.load(ROOT / "problems" / "eight_ray.toml")
    python = best_of(lambda: eight.simulate(samples_per_period=64), 300)
    library = min(eight._library_simulate_seconds(samples_per_period=64, repeats=300) for _ in range(7))
    print(f"8-ray simulate, 64 samples: Python {python * 1e6:.1f} µs, library {library * 1e6:.1f} µs, "
          f"overhead {100 * (python / library - 1):.1f} %")

    paper = finopt.load(ROOT / "problems" / "two_ray_paper.toml")
    phases = np.arange(0.0, 181.0, 1.0)
    amplitudes = np.arange(10.0, 65.0, 1.0)
    sweep_python = best_of(lambda: paper.sweep(phases, amplitude_deg=amplitudes), 1, rounds=5)
    subprocess.run(["cargo", "build", "--quiet", "--release", "--bin", "finopt"], cwd=ROOT, check=True)
    binary = ROOT / "target" / "release" / "finopt"
    with tempfile.TemporaryDirectory() as tmp:
        command = [str(binary), "sweep", str(ROOT / "problems" / "two_ray_paper.toml"), "--phase-deg", "0:180:1",
                   "--amplitude-deg", "10:64:1", "--out", str(pathlib.Path(tmp) / "sweep.csv")]
        sweep_cli = best_of(lambda: subprocess.run(command, check=True, capture_output=True), 1, rounds=5)
    gaits = len(phases) * len(amplitudes)
    print(f"sweep of {gaits} gaits: Python {sweep_python:.3f} s, CLI {sweep_cli:.3f} s, "
          f"Python/CLI {sweep_python / sweep_cli:.2f}")


if __name__ == "__main__":
    main()
