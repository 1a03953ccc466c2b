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
   output's max |value| and prints the worst, then the timings.

Run from the repository root (CARGO_TARGET_DIR is honoured):

    python3 scripts/peer_dlsim.py [--steps 20000]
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


def compare(steps: int) -> int:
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
    ok = bool(rel[worst] <= TOLERANCE)
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--compare-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.compare_only:
        return compare(args.steps)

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
    ).returncode


if __name__ == "__main__":
    sys.exit(main())
