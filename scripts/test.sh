#!/usr/bin/env bash
# Every test of the project, on a fresh machine: builds the extension into a fresh
# virtual environment, then runs the workspace's cargo tests and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)

venv=.venv-test
python3 -m venv --clear "$venv"
# shellcheck disable=SC1091
source "$venv/bin/activate"
python -m pip install --quiet --upgrade pip
python -m pip install --quiet "maturin>=1.5,<2" -r python/requirements-test.txt

# One build for both: the `ci` profile (Cargo.toml) is release without LTO and with the
# crates' debug assertions on; the extension and the cargo tests resolve the same
# dependency graph, so the tests reuse the extension's compiled dependencies.
echo "== building the extension (profile ci) into $venv"
maturin develop --profile ci --quiet

echo "== cargo tests (Rust workspace, profile ci)"
cargo test --profile ci --workspace --exclude flexrobot-python --no-fail-fast

echo "== rustdoc (the crates' docs build, every link resolving)"
# the ci profile, whose dependencies the tests built (the default profile would check
# them all again: four minutes against one)
RUSTDOCFLAGS="-D warnings" cargo doc --profile ci --no-deps --quiet -p ekf -p flexrobot -p tuner

echo "== pytest (Python package, two processes)"
# a test file to a process (`loadfile`), so each module's fixtures are built once: the
# suite takes about 220 s so, against 320 s in one process, on the project's two cores
python -m pytest -q -n 2 --dist loadfile

echo "== all tests passed in $(( $(date +%s) - start )) s"
