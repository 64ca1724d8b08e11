# Sourced by the launcher: makes sure the Python environment in .venv next to this file exists
# and matches requirements.txt, creating it on first use. Creation runs under an flock, so two
# processes starting at once neither race nor install twice. Sets $venv_python.

oofem_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$oofem_dir/.venv"
req="$oofem_dir/requirements.txt"
stamp="$venv/.requirements.sha256"
python="${OOFEM_PYTHON:-python3.11}"

want="$(sha256sum "$req" | cut -d' ' -f1)"
if [[ ! -x "$venv/bin/python" || "$(cat "$stamp" 2>/dev/null)" != "$want" ]]; then
    exec 9>"$oofem_dir/.venv.lock"
    flock 9
    # Re-check under the lock: another process may have finished it meanwhile.
    if [[ ! -x "$venv/bin/python" || "$(cat "$stamp" 2>/dev/null)" != "$want" ]]; then
        if ! command -v "$python" >/dev/null 2>&1; then
            echo "oofem-participant: $python not found (the oofem wheel needs CPython 3.11; set OOFEM_PYTHON)" >&2
            exit 1
        fi
        echo "oofem-participant: creating the Python environment in $venv (first use)" >&2
        rm -rf "$venv"
        if ! "$python" -m venv "$venv" >&2 ||
           ! "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req" >&2; then
            echo "oofem-participant: creating $venv from $req failed" >&2
            rm -rf "$venv"
            exit 1
        fi
        echo "$want" > "$stamp"
    fi
    flock -u 9
    exec 9>&-
fi
venv_python="$venv/bin/python"
export PYTHONPATH="$oofem_dir${PYTHONPATH:+:$PYTHONPATH}"
