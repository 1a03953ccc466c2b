#!/usr/bin/env python3
"""Runs the Python snippets of GUIDE.md on the files they read.

Usage: guide_snippets.py DFACS_BINARY [WORK_DIR]

Makes the files with the guide's own commands (each must appear in GUIDE.md
as written), then runs every ```python block of GUIDE.md in order (but
those of "Using dfacs from Python", which need the package), in one
namespace (a later block may use an earlier one's imports), with WORK_DIR as
the current directory, and checks what each one computed. Needs numpy, mcap
and mcap-protobuf-support (tests/guide.rs installs them into a virtual
environment under target/). Exits non-zero on the first failure.
"""

import contextlib
import io
import math
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The commands whose files the snippets read, as GUIDE.md gives them (after
# `dfacs ` or `cargo run --release -- `).
COMMANDS = [
    "dfacs force-injection --out out/force-injection",
    "dfacs budget --output F_y1 --scheme simple --degraded --out out/budget-fy1",
    "dfacs montecarlo --scenario scenarios/montecarlo.toml --realizations 16 --out out/mc",
    "dfacs asd out/force-injection/simple.mcap --topic /dfacs/commands --field F_y1 --out fy1.csv",
]


def flat(text):
    return " ".join(text.split())


def fail(message):
    print(f"guide snippets: {message}", file=sys.stderr)
    sys.exit(1)


def check_first(ns):
    import numpy as np

    freq, fy1, share = ns["freq"], ns["fy1"], ns["share"]
    if not (len(freq) == len(fy1) > 100 and np.all(freq > 0) and np.all(np.isfinite(fy1))):
        fail(f"asd.csv: {len(freq)} frequencies, {len(fy1)} values")
    if not (np.all(share >= 0) and np.all(share <= 1)):
        fail("budget.csv: a source's share of the PSD outside [0, 1]")


def check_campaign(ns, printed):
    ok, failed, residual = ns["ok"], ns["failed"], ns["residual"]
    if len(ok) + len(failed) != 16 or len(residual) != len(ok):
        fail(f"realizations.csv: {len(ok)} ok, {len(failed)} failed of 16")
    if not all(math.isfinite(r) and 0 <= r < 1 for r in residual):
        fail("realizations.csv: an isolation residual outside [0, 1)")
    if not re.fullmatch(r"\d+ ok, \d+ failed, median residual \S+\n", printed):
        fail(f"the campaign snippet printed {printed!r}")


def check_asd(ns):
    import numpy as np

    s = ns["s"]
    if s.dtype.names != ("freq_hz", "asd") or not np.all(s["asd"] > 0):
        fail(f"fy1.csv: columns {s.dtype.names}")


def check_log(ns, printed):
    meta, t, fy1 = ns["meta"], ns["t"], ns["fy1"]
    if meta["scheme"] != "optimal" or meta["status"] != "complete":
        fail(f"optimal.mcap metadata: {meta}")
    if not (len(t) == len(fy1) > 0 and float(ns["settling_s"]) > 0):
        fail(f"optimal.mcap: {len(t)} times, {len(fy1)} F_y1 values")
    if t != sorted(t) or "[experiments" not in ns["scenario"]:
        fail("optimal.mcap: times out of order or no scenario attached")
    if not printed.startswith("optimal complete "):
        fail(f"the log snippet printed {printed!r}")


def made_before(guide, block_start):
    """The `--out` targets of the commands in the ```sh blocks before `block_start`."""
    made = []
    for sh in re.finditer(r"^```sh\n(.*?)^```", guide[:block_start], flags=re.S | re.M):
        made += re.findall(r"--out (\S+)", sh.group(1))
    return made


def check_order(guide):
    """Every file a python block reads is made by a command shown before it."""
    for k, block in enumerate(re.finditer(r"^```python\n(.*?)^```", guide, flags=re.S | re.M)):
        made = made_before(guide, block.start())
        for path in re.findall(r'"((?:out/)?[\w./-]+\.(?:csv|mcap|json))"', block.group(1)):
            if not any(path == m or path.startswith(m.rstrip("/") + "/") for m in made):
                fail(f"python block {k + 1} reads {path}, which no command before it makes")


def main():
    if len(sys.argv) < 2:
        fail(__doc__)
    dfacs = os.path.abspath(sys.argv[1])
    work = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="dfacs-snippets-")
    os.makedirs(work, exist_ok=True)
    with open(os.path.join(ROOT, "GUIDE.md"), encoding="utf-8") as f:
        guide = f.read()
    for command in COMMANDS:
        args = command.split()[1:]
        if flat(" ".join(args)) not in flat(guide):
            fail(f"GUIDE.md no longer gives `{command}`")
        args = [os.path.join(ROOT, a) if a.startswith("scenarios/") else a for a in args]
        run = subprocess.run([dfacs, *args], cwd=work, capture_output=True, text=True)
        if run.returncode != 0:
            fail(f"`{command}` failed: {run.stderr.strip()}")
    # The blocks of "Using dfacs from Python" need the package itself:
    # crates/python/tests runs them (test_guide.py).
    guide = re.sub(r"^## Using dfacs from Python\n.*?(?=^## )", "", guide, flags=re.S | re.M)
    check_order(guide)
    blocks = re.findall(r"^```python\n(.*?)^```", guide, flags=re.S | re.M)
    checks = [
        lambda ns, out: check_first(ns),
        check_campaign,
        lambda ns, out: check_asd(ns),
        check_log,
    ]
    if len(blocks) != len(checks):
        fail(f"GUIDE.md has {len(blocks)} python blocks, this script checks {len(checks)}")
    os.chdir(work)
    ns = {}
    for k, (block, check) in enumerate(zip(blocks, checks)):
        printed = io.StringIO()
        try:
            with contextlib.redirect_stdout(printed):
                exec(compile(block, f"GUIDE.md python block {k + 1}", "exec"), ns)
        except Exception as e:  # noqa: BLE001 - report any failure of a snippet
            fail(f"python block {k + 1} raised {type(e).__name__}: {e}")
        check(ns, printed.getvalue())
    print(f"guide snippets: {len(blocks)} python blocks ran and checked in {work}")


if __name__ == "__main__":
    main()
