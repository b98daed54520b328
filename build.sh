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
# The FMUs (PythonFMU, native FMI 2.0, native FMI 3.0 in dist/fmi3/) and SSP files are rebuilt only when a source they are made
# from changed (the library, the FMU sources and builds, the master and the systems that the SSP build takes its
# wiring and scenarios from, the pinned dependencies), so that dist/ stays byte-identical between runs: studies are
# pinned to the SSP's SHA-256 and resume only on the same FMUs.
sources=$( { printf '%s\n' pyproject.toml build.sh; find omnimav_fmu fmu_src harness/cosim harness/systems -type f \
             \( -name '*.py' -o -name '*.c' -o -name '*.h' -o -name '*.in' \) -not -path '*/__pycache__/*'; } |
          sort | xargs sha256sum | sha256sum | cut -d' ' -f1)
built=dist/.sources.sha256
outputs="OmniMavPlant OmniMavPlantServo OmniMavPlantType1 OmniMavController OmniMavControllerServo OmniMavReference"
complete=yes
for name in $outputs; do
    for file in "$name.fmu" "${name}Native.fmu" "fmi3/${name}Native.fmu"; do [ -f "dist/$file" ] || complete=no; done
done
for name in ClosedLoop ClosedLoopServo; do
    for file in "$name.ssp" "${name}Native.ssp" "fmi3/${name}Native.ssp"; do [ -f "dist/$file" ] || complete=no; done
done
if [ "$complete" = yes ] && [ -f "$built" ] && [ "$(cat "$built")" = "$sources" ]; then
    echo "dist/ is up to date with the sources"
else
    rm -f "$built"
    .venv/bin/python -m fmu_src.build.pythonfmu dist
    .venv/bin/python -m fmu_src.build.native dist
    .venv/bin/python -m harness.systems.ssp_build dist
    echo "$sources" > "$built"
fi
# The master's compiled stepping loop (harness/cosim/compiled_loop.c), cached under its source's hash:
# compiled here so that no run pays for it (a run compiles it itself if it is missing).
.venv/bin/python -m harness.cosim.compiled_loop > /dev/null
# The project's bytecode, written here so that no run compiles it (PYTHONDONTWRITEBYTECODE environments
# would otherwise compile every module again in every process).
.venv/bin/python -m compileall -q omnimav_fmu fmu_src harness > /dev/null
