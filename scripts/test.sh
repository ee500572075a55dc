#!/usr/bin/env bash
# The test suite, as the README gives it: `scripts/test.sh` (arguments go to `cargo test`).
#
# Some tests read graspbed's outputs with Python the way training code does (numpy loads the
# pickles and NPZ files; scikit-learn cross-checks the metrics), and tests/http_models.rs
# serves a model with FastAPI on uvicorn, over https with a certificate made by trustme. When
# the machine's python3 lacks those packages, this script makes a virtual environment with
# them, in target/test-venv (adding what an older one lacks), and puts it first on PATH for
# the tests. The tests run in the release
# profile, so they share every compiled dependency with `cargo run --release`.
set -euo pipefail
cd "$(dirname "$0")/.."

PY_PACKAGES=(numpy scikit-learn fastapi uvicorn trustme)

python_ready() {
    "$1" -c "import numpy, sklearn, fastapi, uvicorn, trustme" >/dev/null 2>&1
}

if ! python_ready python3; then
    venv=target/test-venv
    if ! python_ready "$venv/bin/python3"; then
        echo "scripts/test.sh: installing ${PY_PACKAGES[*]} into $venv (once)" >&2
        mkdir -p target
        [ -x "$venv/bin/python3" ] || python3 -m venv "$venv" || {
            echo "scripts/test.sh: python3 -m venv failed: install python3-venv (Debian) or run pip install ${PY_PACKAGES[*]}" >&2
            exit 1
        }
        "$venv/bin/python3" -m pip install --quiet --disable-pip-version-check "${PY_PACKAGES[@]}"
    fi
    PATH="$PWD/$venv/bin:$PATH"
    export PATH
fi
python3 -c "import numpy, sklearn, fastapi, uvicorn; print('python', __import__('sys').version.split()[0], 'numpy', numpy.__version__, 'scikit-learn', sklearn.__version__, 'fastapi', fastapi.__version__, 'uvicorn', uvicorn.__version__)"

exec cargo test --release "$@"
