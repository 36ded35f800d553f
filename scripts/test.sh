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

echo "== building the extension (release) into $venv"
maturin develop --release --quiet

echo "== cargo tests (Rust workspace)"
cargo test --workspace --exclude flexrobot-python --no-fail-fast

echo "== pytest (Python package)"
python -m pytest -q

echo "== all tests passed in $(( $(date +%s) - start )) s"
