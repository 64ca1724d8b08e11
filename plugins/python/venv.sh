# Sourced by a Python participant's launcher: makes sure its virtual environment exists, matches
# its requirements file and holds the current cosim_kit (this folder), creating or updating it on
# first use. Creation runs under an flock, so two processes starting at once neither race nor
# install twice. The caller sets:
#   venv_dir           the environment's folder (git-ignored), e.g. plugins/oofem/.venv
#   venv_requirements  its requirements file (pinned versions from PyPI)
#   venv_interpreter   the CPython to create it with (default python3.11)
#   venv_label         the participant's name for messages
#   venv_options       extra `python -m venv` options (optional, e.g. --system-site-packages)
# and gets $venv_python, the environment's interpreter.

kit_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv_interpreter="${venv_interpreter:-python3.11}"
venv_stamp="$venv_dir/.requirements.sha256"
venv_kit_stamp="$venv_dir/.cosim_kit.sha256"

# The requirements decide a rebuild; the kit's sources only a reinstall of the kit.
venv_want="$(cat "$venv_requirements" <(echo "${venv_options:-}") | sha256sum | cut -d' ' -f1)"
venv_kit_want="$(cd "$kit_dir" && cat pyproject.toml $(ls cosim_kit/*.py | sort) | sha256sum | cut -d' ' -f1)"

venv_ready() {
    [[ -x "$venv_dir/bin/python" && "$(cat "$venv_stamp" 2>/dev/null)" == "$venv_want" &&
       "$(cat "$venv_kit_stamp" 2>/dev/null)" == "$venv_kit_want" ]]
}

if ! venv_ready; then
    exec 9>"$venv_dir.lock"
    flock 9
    # Re-check under the lock: another process may have finished it meanwhile.
    if [[ ! -x "$venv_dir/bin/python" || "$(cat "$venv_stamp" 2>/dev/null)" != "$venv_want" ]]; then
        if ! command -v "$venv_interpreter" >/dev/null 2>&1; then
            echo "$venv_label: $venv_interpreter not found (set the interpreter variable named in the README)" >&2
            exit 1
        fi
        echo "$venv_label: creating the Python environment in $venv_dir (first use)" >&2
        rm -rf "$venv_dir"
        # shellcheck disable=SC2086 # venv_options is a list of options
        if ! "$venv_interpreter" -m venv ${venv_options:-} "$venv_dir" >&2 ||
           ! "$venv_dir/bin/python" -m pip install --quiet --disable-pip-version-check -r "$venv_requirements" >&2; then
            echo "$venv_label: creating $venv_dir from $venv_requirements failed" >&2
            rm -rf "$venv_dir"
            exit 1
        fi
        echo "$venv_want" > "$venv_stamp"
    fi
    if [[ "$(cat "$venv_kit_stamp" 2>/dev/null)" != "$venv_kit_want" ]]; then
        # A real (not editable) install of the kit, as a user's `pip install plugins/python`
        # makes it; its dependencies are pinned in the requirements, so nothing is fetched here.
        build="$(mktemp -d)"
        if ! cp -r "$kit_dir/pyproject.toml" "$kit_dir/README.md" "$kit_dir/cosim_kit" "$build/" ||
           ! "$venv_dir/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
               --no-build-isolation --force-reinstall "$build" >&2; then
            echo "$venv_label: installing cosim_kit from $kit_dir into $venv_dir failed" >&2
            rm -rf "$build"
            exit 1
        fi
        rm -rf "$build"
        echo "$venv_kit_want" > "$venv_kit_stamp"
    fi
    flock -u 9
    exec 9>&-
fi
venv_python="$venv_dir/bin/python"
