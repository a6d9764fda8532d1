#!/usr/bin/env bash
# Bootstrap the pneu-twin workspace from PyPI: .venv, the CMake path fix, colcon build,
# and the `pneu` command.  Idempotent: each stage runs only when its inputs changed.
# Touches nothing outside the repository.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"
PYTHON="${PYTHON:-python3}"
cd "$REPO"

say() { printf 'bootstrap: %s\n' "$*"; }
hash_of() { cat "$@" | sha256sum | cut -d' ' -f1; }

# --- 1. the virtual environment, from the pinned lock file -------------------------
# The ROS wheels are cp311 only.
if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
    echo "bootstrap: $PYTHON is $("$PYTHON" --version 2>&1); the ROS 2 Jazzy wheels need Python 3.11 (set PYTHON=...)" >&2
    exit 1
fi
venv_key="$(hash_of requirements-lock.txt)"
if [ "$(cat "$VENV/.pneu-venv-key" 2>/dev/null)" != "$venv_key" ]; then
    say "creating .venv from requirements-lock.txt"
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check pip==26.0.1
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements-lock.txt
    echo "$venv_key" > "$VENV/.pneu-venv-key"
    rm -f "$VENV/.pneu-build-key"
fi

# --- 2. the CMake export-path snag ---------------------------------------------------
# The message wheels' exported CMake files name the include directories of the
# machine they were built on; CMake refuses to generate while those are missing.
# Point them at this venv's Python and numpy headers (files inside .venv only).
read -r py_inc np_inc < <("$VENV/bin/python" -c \
    'import sysconfig, numpy; print(sysconfig.get_paths()["include"], numpy.get_include())')
mapfile -t stale < <(grep -l '/opt/python/cp311-cp311' "$VENV"/share/*/cmake/*Export*.cmake 2>/dev/null || true)
if [ "${#stale[@]}" -gt 0 ]; then
    say "rewriting wheel-build include paths in ${#stale[@]} CMake export files"
    sed -i \
        -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${np_inc}#g" \
        -e "s#/opt/python/cp311-cp311/include/python3.11#${py_inc}#g" \
        "${stale[@]}"
fi

# --- 3. colcon build -----------------------------------------------------------------
# --symlink-install: Python sources are used in place, so editing a .py file needs no
# rebuild; only build inputs (manifests, setup files, CMake, messages) trigger one.
# shellcheck source=scripts/env.sh
source "$REPO/scripts/env.sh" --no-install
build_inputs=(requirements-lock.txt $(git ls-files -co --exclude-standard -- \
    'pneu_*/package.xml' 'pneu_*/setup.py' 'pneu_*/setup.cfg' 'pneu_*/CMakeLists.txt' \
    'pneu_*/msg/*' 'pneu_*/resource/*' 2>/dev/null | sort))
build_key="$(hash_of "${build_inputs[@]}")"
if [ "$(cat "$VENV/.pneu-build-key" 2>/dev/null)" != "$build_key" ] || [ ! -f install/setup.bash ]; then
    say "colcon build"
    colcon --log-base log build --symlink-install --event-handlers console_cohesion- summary+ \
        --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python"
    echo "$build_key" > "$VENV/.pneu-build-key"
fi

# --- 4. the `pneu` command -----------------------------------------------------------
cat > "$VENV/bin/pneu" <<WRAP
#!/usr/bin/env bash
# pneu-twin front door (written by scripts/bootstrap.sh): sets up the ROS environment
# of this workspace and runs the pneu command line.
source "$REPO/scripts/env.sh" || exit \$?
exec python -m pneu_twin.cli "\$@"
WRAP
chmod +x "$VENV/bin/pneu"
say "ready ($(du -sh "$VENV" | cut -f1) in .venv)"
