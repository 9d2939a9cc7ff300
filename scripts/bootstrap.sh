#!/usr/bin/env bash
# Create the virtual environment with a Python 3.12 interpreter and install the project into it.
# Usage: scripts/bootstrap.sh VENV_DIR
set -euo pipefail
venv="${1:-.venv}"

find_python() {
  local candidate
  for candidate in "${XEKBC_PYTHON:-}" python3.12; do
    if [ -n "$candidate" ] && command -v "$candidate" >/dev/null 2>&1 \
      && "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null; then
      command -v "$candidate"; return 0
    fi
  done
  if command -v pyenv >/dev/null 2>&1; then
    for candidate in $(ls -d "$(pyenv root)"/versions/3.12* 2>/dev/null | sort -V -r); do
      if [ -x "$candidate/bin/python" ]; then echo "$candidate/bin/python"; return 0; fi
    done
  fi
  for candidate in "$HOME"/.pyenv/versions/3.12*/bin/python /usr/bin/python3.12 /usr/local/bin/python3.12; do
    if [ -x "$candidate" ]; then echo "$candidate"; return 0; fi
  done
  return 1
}

if [ ! -x "$venv/bin/python" ]; then
  if ! python=$(find_python); then
    echo "error: lerobot_xekbc needs Python 3.12 (LeRobot 0.6 requires it) and none was found." >&2
    echo "       Install one (e.g. 'pyenv install 3.12') or point XEKBC_PYTHON at a python3.12 executable." >&2
    exit 1
  fi
  echo "creating $venv with $python"
  "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade pip
fi
echo "installing lerobot_policy_xekbc (editable) and its dependencies into $venv"
"$venv/bin/python" -m pip install --quiet --editable ".[test]"
