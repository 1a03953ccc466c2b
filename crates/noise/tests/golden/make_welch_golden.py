#!/usr/bin/env python3
"""Generate the scipy.signal.welch golden file used by tests/welch_golden.rs.

Run from anywhere: it builds its own virtual environment in the system temp folder,
installs numpy and scipy there, and writes welch_golden.json beside itself.

    python3 make_welch_golden.py

Input: 4096 samples of numpy's default_rng(1) standard normal noise plus a
0.7 * cos sine at 1.3 Hz and a slow ramp (so 'linear' detrend matters),
sampled at fs = 10 Hz. Each case is scipy.signal.welch with window='hann',
nperseg=512, noverlap=256 (or 384), scaling='density', return_onesided=True.
"""
import json
import os
import subprocess
import sys
import tempfile
import venv

HERE = os.path.dirname(os.path.abspath(__file__))
# A throwaway environment with numpy and scipy, in the system temp folder.
VENV = os.path.join(tempfile.gettempdir(), "dfacs-noise-golden-venv")


def ensure_venv():
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        venv.create(VENV, with_pip=True)
        subprocess.check_call([py, "-m", "pip", "install", "--quiet", "numpy", "scipy"])
    return py


def generate():
    import numpy as np
    import scipy
    from scipy import signal

    fs = 10.0
    n = 4096
    rng = np.random.default_rng(1)
    t = np.arange(n) / fs
    x = rng.standard_normal(n) + 0.7 * np.cos(2 * np.pi * 1.3 * t) + 0.002 * t
    cases = []
    for nperseg, noverlap in [(512, 256), (512, 384)]:
        for detrend in ["constant", "linear", False]:
            for average in ["mean", "median"]:
                f, p = signal.welch(
                    x,
                    fs=fs,
                    window="hann",
                    nperseg=nperseg,
                    noverlap=noverlap,
                    detrend=detrend,
                    scaling="density",
                    return_onesided=True,
                    average=average,
                )
                cases.append(
                    {
                        "nperseg": nperseg,
                        "noverlap": noverlap,
                        "detrend": detrend if detrend else "none",
                        "average": average,
                        "freq_hz": [float(v) for v in f],
                        "psd": [float(v) for v in p],
                    }
                )
    out = {
        "generator": "make_welch_golden.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "fs_hz": fs,
        "window": "hann",
        "input": [float(v) for v in x],
        "cases": cases,
    }
    with open(os.path.join(HERE, "welch_golden.json"), "w") as fh:
        json.dump(out, fh, separators=(",", ":"))


if __name__ == "__main__":
    if os.environ.get("DFACS_GOLDEN_INNER") == "1":
        generate()
    else:
        py = ensure_venv()
        env = dict(os.environ, DFACS_GOLDEN_INNER="1")
        subprocess.check_call([py, os.path.abspath(__file__)], env=env)
