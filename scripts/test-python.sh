#!/usr/bin/env bash
# The Python package's tests: builds the wheel from python/ (maturin, release profile, in
# this checkout's target/ so it reuses what `cargo build --release` compiled), installs it
# into the virtual environment target/test-venv (made once, as scripts/test.sh does) with
# maturin, pytest, numpy and gymnasium (small: the env's Gymnasium spaces are tested; torch,
# gigabytes, is not installed and its Dataset path is skipped), and runs python/tests with
# that interpreter from an empty folder (the package must work away from the checkout).
# Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=target/test-venv
if [ ! -x "$venv/bin/python3" ]; then
    mkdir -p target
    python3 -m venv "$venv" || {
        echo "scripts/test-python.sh: python3 -m venv failed: install python3-venv (Debian)" >&2
        exit 1
    }
fi
"$venv/bin/python3" -m pip install --quiet --disable-pip-version-check maturin pytest numpy gymnasium
wheels=target/wheels
rm -f "$wheels"/graspbed-*.whl
"$venv/bin/maturin" build --release --manifest-path python/Cargo.toml --out "$wheels" --quiet
"$venv/bin/python3" -m pip install --quiet --disable-pip-version-check --force-reinstall \
    --no-deps "$wheels"/graspbed-*.whl
# The wheel's console script comes first on PATH: tests that drive the graspbed command find
# it even where `cargo build --release` never ran.
PATH="$root/$venv/bin:$PATH"
export PATH
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
exec "$root/$venv/bin/python3" -m pytest -q -p no:cacheprovider "$root/python/tests" "$@"
