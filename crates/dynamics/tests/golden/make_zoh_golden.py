#!/usr/bin/env python3
"""Golden file for dfacs-dynamics' ZOH discretisation: scipy.signal.cont2discrete.

Creates its own virtual environment (under target/golden-venv), installs
numpy and scipy there, discretises a small continuous system that has the
features of the DFACS plant (a singular double integrator, a stiffness
coupling, a lever-like cross term, inputs of very different scales) and
writes zoh_golden.json beside this script.

Run from the repository root:  python3 crates/dynamics/tests/golden/make_zoh_golden.py
"""
import json
import os
import subprocess
import sys
import venv

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", "..", ".."))
VENV = os.path.join(ROOT, "target", "golden-venv")


def ensure_venv():
    python = os.path.join(VENV, "bin", "python")
    if not os.path.exists(python):
        venv.create(VENV, with_pip=True)
        subprocess.check_call([python, "-m", "pip", "install", "--quiet", "numpy", "scipy"])
    return python


def main():
    import numpy as np
    from scipy.signal import cont2discrete

    # States: x, y (double integrators), theta with a stiffness, plus rates.
    a = np.zeros((6, 6))
    a[0, 3] = a[1, 4] = a[2, 5] = 1.0
    a[3, 0] = -2.8e-6          # stiffness (s^-2)
    a[4, 2] = 0.25 * 1e-3      # lever-like coupling from an angle
    a[5, 2] = -4.0e-6
    a[5, 5] = -1e-3            # a little damping
    b = np.zeros((6, 3))
    b[3, 0] = 1.0 / 1.928      # force on a test mass
    b[4, 1] = 1.0 / 2000.0     # force on the spacecraft
    b[5, 2] = 1.0 / 1050.0     # torque on the spacecraft
    b[3, 1] = -1.0 / 2000.0
    c = np.eye(6)
    d = np.zeros((6, 3))
    dt = 0.1
    ad, bd, _, _, _ = cont2discrete((a, b, c, d), dt, method="zoh")
    import scipy
    out = {
        "generator": f"scipy {scipy.__version__} signal.cont2discrete(method='zoh')",
        "dt_s": dt,
        "a": a.tolist(),
        "b": b.tolist(),
        "ad": ad.tolist(),
        "bd": bd.tolist(),
    }
    with open(os.path.join(HERE, "zoh_golden.json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    if os.environ.get("DFACS_GOLDEN_VENV") != "1":
        python = ensure_venv()
        env = dict(os.environ, DFACS_GOLDEN_VENV="1")
        sys.exit(subprocess.call([python, os.path.abspath(__file__)], env=env))
    main()
