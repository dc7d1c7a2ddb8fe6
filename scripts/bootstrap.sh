#!/usr/bin/env bash
# Set up .venv with everything lightcheck needs, from nothing, on Debian 12.
#   - Python 3.11 with venv (apt-get python3 python3-venv if missing, as root)
#   - libLLVM >= 19 for Dr.Jit's LLVM backend (apt-get libllvm19 if Dr.Jit would load an older one)
#   - the project and its test dependencies, editable, in .venv
#   - system packages the tests and the report need: Chromium (the browser tests) and Mesa's EGL
#     and OpenGL drivers (the GLSL renderer, headless on llvmpipe)
# Idempotent: `make` runs it when pyproject.toml is newer than .venv/.installed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
VENV=.venv

as_root() {
  if [ "$(id -u)" = 0 ]; then "$@"; else
    echo "bootstrap: need root to run: $*  (run it yourself, then 'make' again)" >&2; exit 1
  fi
}
apt_install() {
  export DEBIAN_FRONTEND=noninteractive
  as_root apt-get install -y --no-install-recommends "$@" >/dev/null 2>&1 || {
    as_root apt-get update >/dev/null && as_root apt-get install -y --no-install-recommends "$@" >/dev/null; }
}

if ! command -v "$PY" >/dev/null 2>&1 || ! "$PY" -c "import venv, ensurepip" >/dev/null 2>&1; then
  echo "bootstrap: installing python3 and python3-venv"
  apt_install python3 python3-venv python3-pip
fi

if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip
fi
"$VENV/bin/python" -m pip install -q -e ".[test]"

llvm_ok() { "$VENV/bin/python" -c "from lightcheck.scenes import runtime; runtime.check_llvm()" 2>/dev/null; }
if ! llvm_ok; then
  echo "bootstrap: Dr.Jit found no usable LLVM (needs >= 19); installing libllvm19"
  apt_install libllvm19
  llvm_ok || { "$VENV/bin/python" -c "from lightcheck.scenes import runtime; runtime.check_llvm()"; exit 1; }
fi
# System packages for the browser tests and the GLSL renderer (installed once, as root).
SYSTEM_PKGS=(chromium libegl1 libegl-mesa0 libgl1-mesa-dri libgles2)
missing=()
for pkg in "${SYSTEM_PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ "${#missing[@]}" -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "bootstrap: installing ${missing[*]}"
    apt_install "${missing[@]}"
  else
    echo "bootstrap: warning: not root, cannot install ${missing[*]} (the browser and GLSL tests need them)" >&2
  fi
fi
touch "$VENV/.installed"
echo "bootstrap: ready ($("$VENV/bin/python" -c 'import drjit as d, mitsuba as m; print("mitsuba", m.__version__, "drjit", d.__version__, "LLVM", ".".join(map(str, d.detail.llvm_version())))'))"
