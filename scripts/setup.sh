#!/usr/bin/env bash
# Set up everything the pipeline needs, idempotently: a virtual environment in .venv with the pinned
# packages (requirements.txt, locked by constraints.txt) and the system libraries for headless rendering.
# Reruns are quick: a stamp records the hash of what was installed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

# System libraries for MuJoCo's headless renderers (EGL / OSMesa); the ray-cast camera needs none.
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  need=()
  for pkg in libegl1 libegl-mesa0 libgl1; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
  done
  if [ ${#need[@]} -gt 0 ]; then
    echo "setup: installing system packages: ${need[*]}"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null) \
      || echo "setup: warning: could not install ${need[*]}; the GL depth path will be unavailable (ray casting still works)"
  fi
fi

stamp=.venv/.installed
want=$(cat requirements.txt requirements-cluster.txt constraints.txt | sha256sum | cut -c1-16)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# requirements-cluster.txt: the cluster profiles' plugins (optional for a user, installed here so their dry runs are tested)
.venv/bin/python -m pip install -q -r requirements.txt -r requirements-cluster.txt -c constraints.txt
echo "$want" > "$stamp"
echo "setup: .venv ready ($(.venv/bin/python --version))"
