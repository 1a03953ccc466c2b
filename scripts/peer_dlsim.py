#!/usr/bin/env python3
"""Peer check of dfacs's stepper against scipy.signal.dlsim.

1. creates a venv under target/peer-venv with numpy and scipy (once);
2. builds `dfacs` and runs the `peer_step` example of dfacs-dynamics, which
   writes deterministic inputs (N x 80), the selected outputs of one
   realisation (N x p) and its timings into target/peer;
3. exports the nominal optimal closed loop with
   `dfacs model --scheme optimal --out target/peer/model.json`;
4. runs `scipy.signal.dlsim((A, B, C, D, dt), u)` from x0 = 0 on the same
   inputs. Both sides use y[n] = C x[n] + D u[n], x[n+1] = A x[n] + B u[n];
5. checks every selected output against dfacs's to 1e-9 relative to that
   output's max |value| and prints the worst, then the timings;
6. times the frequency domain: numpy's bare `C (z I - A)^-1 B + D` on 1000
   log-spaced frequencies 1e-5..4.9 Hz (a loop of `numpy.linalg.solve`),
   all inputs to all outputs and the 44 noise sources to F_y1 (the shape
   of a noise budget), against the whole `dfacs budget --output F_y1
   --points 1000` process (loop assembly, noise fits, responses, CSV, SVG);
7. times whole `dfacs montecarlo` processes, work noise_rms, 16
   realisations x 2.02e5 steps (200 s settling + 20000 s at 10 Hz, 44 noise
   streams each), one thread, default batch of 8: loops identical (only a
   thrust floor dispersed) and loops dispersed (opening angle 59-61 deg and
   drag-free bandwidth 0.15-0.25 Hz: every realisation its own loop), in ns
   per realisation-step against dlsim's time per step.

With `--baseline-dfacs PATH` the budget and campaign processes are timed for
that binary too, interleaved in the same run (before/after a change).

Run from the repository root (CARGO_TARGET_DIR is honoured):

    python3 scripts/peer_dlsim.py [--steps 20000] [--baseline-dfacs PATH]
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "target" / "peer-venv"
OUT = ROOT / "target" / "peer"
TOLERANCE = 1e-9
DLSIM_RUNS = 3
FREQ_POINTS = 1000
FREQ_RUNS = 5
CAMPAIGN_REALIZATIONS = 16
CAMPAIGN_RUNS = 5

# The [montecarlo] sections appended to scenarios/nominal.toml.
CAMPAIGN_BASE = """
[montecarlo]
seed = 16
work = ["noise_rms"]
scheme = "optimal"
outputs = ["F_y1", "tm1_x"]
band_hz = [0.001, 0.1]
duration_s = 20000.0
settle_s = 200.0
"""
CAMPAIGNS = {
    "identical loops": CAMPAIGN_BASE + """
[[montecarlo.dispersion]]
path = "noise.thrust.force_floor_n_per_sqrt_hz[0]"
distribution = "log_uniform"
low = 1.0e-7
high = 4.0e-7
""",
    "dispersed loops": CAMPAIGN_BASE + """
[[montecarlo.dispersion]]
path = "geometry.opening_angle_deg"
distribution = "uniform"
low = 59.0
high = 61.0

[[montecarlo.dispersion]]
path = "control.drag_free_bandwidth_hz"
distribution = "uniform"
low = 0.15
high = 0.25
""",
}


def venv_python() -> Path:
    return VENV / "bin" / "python"


def ensure_venv() -> None:
    """Create the venv and install numpy + scipy, unless already there."""
    py = venv_python()
    if py.exists():
        ok = subprocess.run(
            [str(py), "-c", "import numpy, scipy"], capture_output=True
        ).returncode == 0
        if ok:
            return
    else:
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", "numpy", "scipy"], check=True
    )


def run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT)


def dfacs_binaries(baseline: str | None) -> list[tuple[str, str]]:
    """(label, path) of this tree's dfacs and of the baseline, if any."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    bins = [("dfacs", str(target / "release" / "dfacs"))]
    if baseline:
        bins.append(("baseline", baseline))
    return bins


def median_of(work, runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return float(sorted(times)[len(times) // 2])


def campaigns(dlsim_us: float, bins: list[tuple[str, str]]) -> None:
    """Whole `dfacs montecarlo` processes against dlsim per step."""
    nominal = (ROOT / "scenarios" / "nominal.toml").read_text()
    steps = (200.0 + 20000.0) * 10.0
    print(f"dfacs montecarlo noise_rms, {CAMPAIGN_REALIZATIONS} realisations x {steps:.3g} steps, "
          f"--threads 1, whole process, median of {CAMPAIGN_RUNS} (interleaved):")
    for name, section in CAMPAIGNS.items():
        scenario = OUT / f"campaign-{name.split()[0]}.toml"
        scenario.write_text(nominal + section)
        def job(binary):
            return lambda: subprocess.run(
                [binary, "montecarlo", "--scenario", str(scenario), "--realizations",
                 str(CAMPAIGN_REALIZATIONS), "--threads", "1", "--out",
                 str(OUT / f"campaign-{name.split()[0]}"), "--overwrite", "--quiet"],
                check=True, capture_output=True,
            )
        times = {label: [] for label, _ in bins}
        for run in range(CAMPAIGN_RUNS):
            # Alternate the order, so neither binary always runs first.
            for label, binary in bins[:: 1 if run % 2 == 0 else -1]:
                times[label].append(median_of(job(binary), 1))
        for label, _ in bins:
            t = sorted(times[label])[CAMPAIGN_RUNS // 2]
            ns = 1e9 * t / (CAMPAIGN_REALIZATIONS * steps)
            print(f"  {label:>8}, {name}: {t:7.2f} s = {ns:7.1f} ns per realisation-step, "
                  f"dlsim / dfacs {1e3 * dlsim_us / ns:6.1f}")


def compare(steps: int, baseline: str | None = None) -> int:
    """Runs inside the venv: the dlsim side and the report."""
    import numpy as np
    import scipy
    from scipy import signal

    header = json.loads((OUT / "peer.json").read_text())
    model = json.loads((OUT / "model.json").read_text())
    a, b, c, d = (np.asarray(model[k], dtype=np.float64) for k in "abcd")
    dt_s = float(model["dt_s"])
    if abs(dt_s - header["dt_s"]) > 0.0 or model["inputs"] != header["inputs"]:
        print("model.json and peer.json disagree on dt_s or the input order")
        return 1

    u = np.fromfile(OUT / header["inputs_file"], dtype="<f8").reshape(
        header["inputs_shape"]
    )
    y_dfacs = np.fromfile(OUT / header["outputs_file"], dtype="<f8").reshape(
        header["outputs_shape"]
    )
    rows = [model["outputs"].index(name) for name in header["outputs"]]

    times_s = []
    for _ in range(DLSIM_RUNS):
        start = time.perf_counter()
        _, y_all, _ = signal.dlsim((a, b, c, d, dt_s), u)
        times_s.append(time.perf_counter() - start)
    y_dlsim = y_all[:, rows]

    scale = np.max(np.abs(y_dlsim), axis=0)
    rel = np.max(np.abs(y_dfacs - y_dlsim), axis=0) / np.where(scale > 0, scale, 1.0)
    worst = int(np.argmax(rel))

    n = header["steps"]
    dlsim_us = 1e6 * float(np.median(times_s)) / n
    timing = header["timing"]
    r1_us = timing["r1_us_per_realisation_step"]
    rm_us = timing["r_many_us_per_realisation_step"]
    r_many = timing["r_many"]

    print(f"numpy {np.__version__}, scipy {scipy.__version__}")
    print(
        f"model: n = {a.shape[0]} states, m = {b.shape[1]} inputs, "
        f"{c.shape[0]} outputs ({len(rows)} compared), dt = {dt_s} s, {n} steps"
    )
    print("max |dfacs - dlsim| / max |dlsim| per output:")
    for name, r, s in zip(header["outputs"], rel, scale):
        print(f"  {name:>10}: {r:.3e}  (max |y| = {s:.3e})")
    print(f"worst: {header['outputs'][worst]} at {rel[worst]:.3e} (tolerance {TOLERANCE:g})")
    print(f"dlsim (median of {DLSIM_RUNS}):        {dlsim_us:9.3f} us/step")
    print(f"dfacs R=1 (median of {timing['runs']}):     {r1_us:9.3f} us/realisation-step")
    print(f"dfacs R={r_many} (median of {timing['runs']}):    {rm_us:9.3f} us/realisation-step")
    print(f"ratio dlsim / dfacs R=1:  {dlsim_us / r1_us:8.1f}")
    print(f"ratio dlsim / dfacs R={r_many}: {dlsim_us / rm_us:8.1f}")
    print(f"ratio dfacs R=1 / R={r_many}:  {r1_us / rm_us:8.2f}")
    if "dense_r1_us_per_realisation_step" in timing:
        d1, dm = timing["dense_r1_us_per_realisation_step"], timing["dense_r_many_us_per_realisation_step"]
        print(f"dense stepper R=1: {d1:9.3f}, R={r_many}: {dm:9.3f} us/realisation-step "
              f"(ratios to dlsim {dlsim_us / d1:.1f}, {dlsim_us / dm:.1f})")
    bins = dfacs_binaries(baseline)
    freqresp(a, b, c, d, dt_s, model, bins)
    campaigns(dlsim_us, bins)
    ok = bool(rel[worst] <= TOLERANCE)
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


def freqresp(a, b, c, d, dt_s, model, bins) -> None:
    """numpy's bare frequency response against the dfacs budget process."""
    import numpy as np

    freqs_hz = np.logspace(np.log10(1e-5), np.log10(4.9), FREQ_POINTS)
    n = a.shape[0]
    eye = np.eye(n)
    sources = [k for k, name in enumerate(model["inputs"]) if name.startswith("noise_")]
    fy1 = model["outputs"].index("F_y1")

    def all_to_all():
        for f in freqs_hz:
            z = np.exp(2j * np.pi * f * dt_s)
            c @ np.linalg.solve(z * eye - a, b) + d

    def budget_shape():
        bs, cs, ds = b[:, sources], c[fy1 : fy1 + 1], d[fy1 : fy1 + 1, sources]
        for f in freqs_hz:
            z = np.exp(2j * np.pi * f * dt_s)
            cs @ np.linalg.solve(z * eye - a, bs) + ds

    budget_out = OUT / "budget"

    def budget_process(dfacs):
        return lambda: subprocess.run(
            [dfacs, "budget", "--output", "F_y1", "--points", str(FREQ_POINTS),
             "--out", str(budget_out), "--overwrite", "--quiet"],
            check=True, capture_output=True,
        )

    t_all = median_of(all_to_all, FREQ_RUNS)
    t_budget = median_of(budget_shape, FREQ_RUNS)
    print(f"frequency domain, {FREQ_POINTS} frequencies, median of {FREQ_RUNS}:")
    print(f"  numpy, all {b.shape[1]} inputs to all {c.shape[0]} outputs: {1e3 * t_all:8.1f} ms")
    print(f"  numpy, {len(sources)} noise sources to F_y1:          {1e3 * t_budget:8.1f} ms")
    for label, dfacs in bins:
        t_process = median_of(budget_process(dfacs), FREQ_RUNS)
        print(f"  {label} budget --output F_y1 --points {FREQ_POINTS}, whole process: "
              f"{1e3 * t_process:8.1f} ms (numpy all-to-all / this {t_all / t_process:6.2f})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--baseline-dfacs", metavar="PATH",
                        help="another dfacs binary to time beside this tree's")
    parser.add_argument("--compare-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.compare_only:
        return compare(args.steps, args.baseline_dfacs)

    ensure_venv()
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    OUT.mkdir(parents=True, exist_ok=True)
    run(["cargo", "build", "--release", "--bin", "dfacs"])
    run(
        [
            "cargo", "run", "--release", "--example", "peer_step", "-p", "dfacs-dynamics",
            "--", str(OUT), str(args.steps),
        ]
    )
    run(
        [
            str(target / "release" / "dfacs"), "model", "--scheme", "optimal",
            "--out", str(OUT / "model.json"),
        ]
    )
    return subprocess.run(
        [str(venv_python()), __file__, "--compare-only", "--steps", str(args.steps)]
        + (["--baseline-dfacs", args.baseline_dfacs] if args.baseline_dfacs else [])
    ).returncode


if __name__ == "__main__":
    sys.exit(main())
