#!/usr/bin/env bash
# Builds the dfacs Python package (crates/python) into a virtual
# environment under the cargo target directory, runs its pytest suite
# against the dfacs binary of the same build, then executes the notebook
# examples/first_study.ipynb (nbclient): the executed notebook and its
# figures go to $CARGO_TARGET_DIR/python-venv/notebook-out.
#
#   scripts/python_check.sh [PYTEST_ARGS...]
#
# The environment: CARGO_TARGET_DIR (default: target/ of this checkout;
# the package's Rust build reuses it, so nothing is compiled twice),
# DFACS_BIN (default: $CARGO_TARGET_DIR/release/dfacs, built if missing),
# CI (true: nothing may be skipped).
#
# Exit status: 0 when pytest and the notebook passed; 77 when the check cannot run here (no
# python3 >= 3.9 with venv, or the Python package index unreachable),
# never under CI=true, where that is a failure; anything else is a failure
# (pytest collecting no test, its exit status 5, among them).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target}
venv=$CARGO_TARGET_DIR/python-venv
requirements=$root/crates/python/tests/requirements.txt

skip() {
    if [ "${CI:-}" = true ]; then
        echo "python check: $1; CI=true, so this fails instead of skipping" >&2
        exit 1
    fi
    echo "python check: SKIPPED: $1" >&2
    exit 77
}

# The package index answers (a pip failure with it reachable is a failure).
index_reachable() {
    "$venv/bin/python" -m pip download --quiet --disable-pip-version-check --no-deps \
        --dest "$venv/probe" pip >/dev/null 2>&1
}

command -v python3 >/dev/null || skip "no python3 on PATH (the package needs CPython >= 3.9)"
python3 -c 'import sys; sys.exit(sys.version_info < (3, 9))' ||
    skip "$(python3 --version 2>&1) is older than the 3.9 the package needs"
python3 -c 'import venv, ensurepip' 2>/dev/null ||
    skip "python3 has no venv/ensurepip (Debian: apt-get install python3-venv)"

if ! cmp -s "$requirements" "$venv/requirements.txt"; then
    rm -rf "$venv"
    python3 -m venv "$venv"
    if ! "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$requirements"; then
        index_reachable || skip "the Python package index is unreachable (pytest, numpy)"
        echo "python check: pip install -r $requirements failed" >&2
        exit 1
    fi
    cp "$requirements" "$venv/requirements.txt"
fi

bin=${DFACS_BIN:-$CARGO_TARGET_DIR/release/dfacs}
if [ ! -x "$bin" ]; then
    cargo build --release --quiet --manifest-path "$root/Cargo.toml" --bin dfacs
fi
export DFACS_BIN=$bin

# The documented install command (maturin comes from the index through
# the build system); --no-deps: numpy is in the requirements already.
start=$(date +%s%N)
if ! "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    --force-reinstall --no-deps "$root/crates/python"; then
    index_reachable || skip "the Python package index is unreachable (maturin)"
    echo "python check: pip install ./crates/python failed" >&2
    exit 1
fi
echo "python check: pip install ./crates/python took $((($(date +%s%N) - start) / 1000000)) ms" >&2

cd "$root/crates/python/tests"
set +e
"$venv/bin/python" -m pytest -p no:cacheprovider -q "$@" .
status=$?
set -e
if [ "$status" -eq 5 ]; then
    echo "python check: pytest collected no test" >&2
    exit 1
fi
[ "$status" -eq 0 ] || exit "$status"

# The notebook, top to bottom, on a fresh kernel of the venv; any cell
# that raises fails the check.
notebook=$root/examples/first_study.ipynb
out=$venv/notebook-out
rm -rf "$out"
mkdir -p "$out"
start=$(date +%s%N)
DFACS_NOTEBOOK_OUT=$out DFACS_ROOT=$root "$venv/bin/python" - "$notebook" "$out" <<'PY'
import os
import sys

import nbclient
import nbformat

path, out = sys.argv[1], sys.argv[2]
nb = nbformat.read(path, as_version=4)
client = nbclient.NotebookClient(
    nb, timeout=600, kernel_name="python3",
    resources={"metadata": {"path": os.path.dirname(path)}})
try:
    client.execute()
finally:
    nbformat.write(nb, os.path.join(out, os.path.basename(path)))
figures = sorted(f for f in os.listdir(out) if f.endswith(".png"))
if not figures:
    sys.exit("python check: the notebook saved no figure")
print(f"python check: {os.path.basename(path)} ran; figures in {out}: {', '.join(figures)}",
      file=sys.stderr)
PY
echo "python check: the notebook took $((($(date +%s%N) - start) / 1000000)) ms" >&2
