"""Times one noise budget and one campaign from Python against the same
work by the CLI.

    python crates/python/bench/budget_vs_cli.py DFACS_BINARY [--repeats 9] [--points 400] [--threads 1] [--realizations 32]

Interleaves, in one run: the in-process call `dfacs.budget(nominal, "F_y1")`
(the package's cost: conversion, GIL release, the library's compute), the
same call in a fresh interpreter (`python -c`, import included), and the
`dfacs budget --output F_y1` process (which also writes budget.csv,
budget.svg and summary.json); then `dfacs.montecarlo` on
scenarios/montecarlo.toml against the `dfacs montecarlo` process (which
writes its folder). Prints the medians and their ratios. A measurement,
not a test.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import dfacs


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dfacs")
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--points", type=int, default=400)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--realizations", type=int, default=32)
    args = parser.parse_args()
    nominal = dfacs.Scenario.nominal()
    snippet = (
        "import dfacs; dfacs.budget(dfacs.Scenario.nominal(), 'F_y1', "
        f"points={args.points}, threads={args.threads})"
    )
    times = {"python call": [], "python process": [], "cli process": []}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(args.repeats):
            t = time.perf_counter()
            dfacs.budget(nominal, "F_y1", points=args.points, threads=args.threads)
            times["python call"].append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-c", snippet], check=True)
            times["python process"].append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run(
                [args.dfacs, "budget", "--output", "F_y1", "--points", str(args.points),
                 "--threads", str(args.threads), "--out", out, "--overwrite", "--quiet"],
                check=True,
            )
            times["cli process"].append(time.perf_counter() - t)
    report("budget", times)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    path = os.path.join(root, "scenarios", "montecarlo.toml")
    campaign = dfacs.Scenario.load(path)
    times = {"python call": [], "cli process": []}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(args.repeats):
            t = time.perf_counter()
            dfacs.montecarlo(campaign, args.realizations, threads=args.threads)
            times["python call"].append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run(
                [args.dfacs, "montecarlo", "--scenario", path, "--realizations", str(args.realizations),
                 "--threads", str(args.threads), "--out", out, "--overwrite", "--quiet"],
                check=True,
            )
            times["cli process"].append(time.perf_counter() - t)
    report(f"campaign of {args.realizations}", times)


def report(what, times):
    cli = statistics.median(times["cli process"])
    for name, values in times.items():
        m = statistics.median(values)
        print(f"{what}: {name:15s} median {m * 1e3:8.1f} ms of {len(values)} (min {min(values) * 1e3:.1f}), {m / cli:.3f} x the CLI process")


if __name__ == "__main__":
    main()
