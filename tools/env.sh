# shellcheck shell=bash
# Shared setup of the README's commands: the repository root and the project's Python
# environment (.venv, created on first use from the pinned tools/requirements.txt and refreshed
# when that file changes). Sourced, not run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROOT
VENV="$ROOT/.venv"
PY="$VENV/bin/python"
REQ="$ROOT/tools/requirements.txt"

ensure_venv() {
    local stamp="$VENV/.requirements.sha256"
    local want
    want="$(sha256sum "$REQ" | cut -d' ' -f1)"
    if [[ ! -x "$PY" ]] || [[ "$(cat "$stamp" 2>/dev/null)" != "$want" ]]; then
        echo "== setting up the Python environment in .venv (from tools/requirements.txt)"
        python3 -m venv "$VENV"
        "$PY" -m pip install --quiet --disable-pip-version-check --upgrade pip
        "$PY" -m pip install --quiet --disable-pip-version-check -r "$REQ"
        echo "$want" >"$stamp"
    fi
    export PYTHONPATH="$ROOT/tools${PYTHONPATH:+:$PYTHONPATH}"
}

# Builds (cargo build --release) and packs both FMUs into dist/; extra arguments go to the packer
# (`--skip-build`: pack what target/release holds).
pack_fmus() {
    echo "== packing the FMUs into dist/ (cargo build --release first, unless --skip-build)"
    (cd "$ROOT" && cargo run --quiet --release -p netpocket-tools --bin pack -- --out "$ROOT/dist" "$@")
}
