# shellcheck shell=bash
# Shared setup of the README's commands: the repository root and the project's Python
# environment (.venv, created on first use from the pinned tools/requirements-test.txt, which
# includes tools/requirements.txt, with netpocket_sim installed editable from pyproject.toml;
# refreshed when any of the three changes). Sourced, not run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROOT
VENV="$ROOT/.venv"
PY="$VENV/bin/python"
REQ="$ROOT/tools/requirements-test.txt"

ensure_venv() {
    local stamp="$VENV/.requirements.sha256"
    local want
    want="$(cat "$REQ" "$ROOT/tools/requirements.txt" "$ROOT/pyproject.toml" | sha256sum | cut -d' ' -f1)"
    if [[ ! -x "$PY" ]] || [[ "$(cat "$stamp" 2>/dev/null)" != "$want" ]]; then
        echo "== setting up the Python environment in .venv (tools/requirements-test.txt, pip install -e .)"
        python3 -m venv "$VENV"
        "$PY" -m pip install --quiet --disable-pip-version-check --upgrade pip
        "$PY" -m pip install --quiet --disable-pip-version-check -r "$REQ"
        "$PY" -m pip install --quiet --disable-pip-version-check --no-deps -e "$ROOT"
        echo "$want" >"$stamp"
    fi
}

# Builds (cargo build --release) and packs both FMUs into dist/; extra arguments go to the packer
# (`--skip-build`: pack what target/release holds).
pack_fmus() {
    echo "== packing the FMUs into dist/ (cargo build --release first, unless --skip-build)"
    (cd "$ROOT" && cargo run --quiet --release -p netpocket-tools --bin pack -- --out "$ROOT/dist" "$@")
}
