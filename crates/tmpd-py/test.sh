#!/usr/bin/env bash
# The Python package's tests: built by pip from the registries alone (maturin, numpy, pytest) into a
# fresh virtual environment, as a user's `pip install` would; run after `cargo test` (it uses the
# `tmpd` binary that built).
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/test-venv
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --progress-bar off ./crates/tmpd-py pytest
TMPD_BIN="$PWD/target/debug/tmpd" "$venv/bin/python" -m pytest -q crates/tmpd-py/tests
