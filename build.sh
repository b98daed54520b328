#!/usr/bin/env bash
# Set up everything on a fresh machine (Python 3.11, pip, gcc): the virtual environment .venv
# with the pinned dependencies, the project installed in it (editable), the generated model
# kernels, and the FMUs and SSP files in dist/. Safe to run again: the install step is skipped
# while pyproject.toml is unchanged.
set -euo pipefail
cd "$(dirname "$0")"
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
stamp=.venv/.omnimav-installed
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    .venv/bin/python -m pip install --quiet --upgrade pip
    .venv/bin/python -m pip install --quiet -e ".[test]"
    echo "$want" > "$stamp"
fi
.venv/bin/python -m fmu_src.build dist
.venv/bin/python -m harness.ssp_build dist
