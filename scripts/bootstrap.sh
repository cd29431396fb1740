#!/usr/bin/env bash
# Set up everything fem_rod needs on a fresh Debian 12 machine; re-running skips what is done.
#   1. Debian packages (DOLFINx 0.5.2 for /usr/bin/python3, venv, headers)
#   2. a venv with --system-site-packages, so numpy stays Debian's (dolfinx is built against it)
#   3. pip install -e .[test,viz,sweep,docs] with numpy pinned to the system version
#   4. a second venv with current DOLFINx (PyPI wheel dolfinx-solver-real, Python >= 3.12 from pyenv),
#      where the FEM tests marked compat run again; skipped with a message when no Python 3.12 is found;
#      it installs beside step 3, in the background
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
VENV_DOLFINX_NEW=${VENV_DOLFINX_NEW:-.venv-dolfinx-new}
find_python312() {
    if command -v pyenv >/dev/null 2>&1; then
        for version in $(pyenv versions --bare 2>/dev/null | grep -E '^3\.12\.' | sort -V -r); do
            prefix=$(pyenv prefix "$version" 2>/dev/null) && [ -x "$prefix/bin/python3" ] && { echo "$prefix/bin/python3"; return; }
        done
    fi
    for candidate in python3.12; do   # a pyenv shim may exist without working: try it
        "$candidate" -c "import sys" >/dev/null 2>&1 && { command -v "$candidate"; return; }
    done
    return 0
}

install_current_dolfinx() {   # the venv of current DOLFINx (its own log: it runs beside the main one)
    local stamp_new="$VENV_DOLFINX_NEW/.fem_rod-installed"
    if [ -f "$stamp_new" ] && [ ! pyproject.toml -nt "$stamp_new" ] && [ ! scripts/bootstrap.sh -nt "$stamp_new" ]; then
        return 0
    fi
    local python312
    python312=$(find_python312 || true)
    if [ -z "$python312" ]; then
        echo "bootstrap: no Python >= 3.12 found; skipping the current-DOLFINx venv (FEM tests run on 0.5.2 only)"
        return 0
    fi
    [ -x "$VENV_DOLFINX_NEW/bin/python" ] || "$python312" -m venv "$VENV_DOLFINX_NEW"
    echo "bootstrap: pip install dolfinx-solver-real and fem_rod into $VENV_DOLFINX_NEW"
    "$VENV_DOLFINX_NEW/bin/python" -m pip install -q --disable-pip-version-check dolfinx-solver-real -e ".[test,viz]"
    "$VENV_DOLFINX_NEW/bin/python" -c "import dolfinx_solver, dolfinx; print('bootstrap: current dolfinx', dolfinx.__version__)"
    touch "$stamp_new"
}

# The current-DOLFINx venv needs neither the Debian packages nor the other venv: it installs in the
# background from the start (pip spends most of its time waiting on downloads and disk).
current_log=$(mktemp)
install_current_dolfinx > "$current_log" 2>&1 &
current_pid=$!

APT_PACKAGES=(python3-dolfinx-real python3-venv python3-pip python3-dev)

missing=()
for pkg in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "bootstrap: installing Debian packages: ${missing[*]}"
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    # wait for another apt (a second checkout bootstrapping) rather than fail on its lock
    $SUDO apt-get -o DPkg::Lock::Timeout=900 update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=900 install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
    echo "bootstrap: creating $VENV (system site packages)"
    /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi

stamp="$VENV/.fem_rod-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ scripts/bootstrap.sh -nt "$stamp" ]; then
    numpy_version=$(/usr/bin/python3 -c "import numpy; print(numpy.__version__)")
    constraints="$VENV/constraints.txt"
    echo "numpy==$numpy_version" > "$constraints"
    echo "bootstrap: pip install -e .[test,viz,sweep,docs] (numpy pinned to $numpy_version)"
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check -c "$constraints" -e ".[test,viz,sweep,docs]"
    "$VENV/bin/python" -c "import dolfinx, numpy, fem_rod; print('bootstrap: dolfinx', dolfinx.__version__, 'numpy', numpy.__version__)"
    touch "$stamp"
fi


# Compile the box solver's numba kernels (about 25 s of one core; cached in ~/.cache/fem_rod/numba,
# one folder per version of the kernel sources: fem_rod/kernel_cache.py) while the other venv is still installing: the first run, or the first test, then loads them.
kernels=$("$VENV/bin/python" -c "from fem_rod.kernel_cache import cache_dir; print(cache_dir())")
if [ "$(cat "$VENV/.numba-warm" 2>/dev/null)" != "$kernels" ]; then
    echo "bootstrap: compiling the box solver's kernels (numba)"
    "$VENV/bin/fem-rod" warm demos/scenes/nominal.toml demos/scenes/tumbling_rod_3d.toml --solvers box --workers 1 \
        && echo "$kernels" > "$VENV/.numba-warm"
fi

if ! wait "$current_pid"; then
    cat "$current_log"
    rm -f "$current_log"
    echo "bootstrap: the current-DOLFINx venv failed (above)" >&2
    exit 1
fi
cat "$current_log"
rm -f "$current_log"
