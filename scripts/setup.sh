#!/usr/bin/env bash
# Installs what vkvol needs on Debian 12 and is quick when nothing is missing:
#   1. the Debian packages (as root: apt-get; otherwise print the exact command and stop),
#   2. the project virtualenv .venv with the pinned Python dependencies.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"

debian_packages=(
  build-essential cmake ninja-build pkg-config clang-format patchelf xz-utils
  glslang-dev glslang-tools spirv-tools libspirv-cross-c-shared-dev
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  libopenexr-dev libpng-dev libopenvdb-dev libboost-dev libopenimageio-dev libglfw3-dev libstb-dev
  xvfb xauth openbox
  nlohmann-json3-dev libcli11-dev libgtest-dev
  python3 python3-venv python3-openvdb
  chromium chromium-driver redis-server postgresql
)
# Extra packages some callers need on top (the tests use it to check the non-root message).
read -r -a extra <<<"${VKVOL_SETUP_EXTRA_PACKAGES:-}"
debian_packages+=("${extra[@]}")

missing=()
for pkg in "${debian_packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done

if ((${#missing[@]})); then
  if [[ $(id -u) -ne 0 ]]; then
    echo "vkvol setup: these Debian packages are missing: ${missing[*]}" >&2
    echo "vkvol setup: install them as root, then run make again:" >&2
    echo "  sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "vkvol setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The virtualenv is rebuilt only when the pinned requirements or the package metadata change.
requirements=pipeline/requirements.txt
stamp=.venv/.vkvol-stamp
want=$(cat "$requirements" pyproject.toml | sha256sum | cut -d' ' -f1)
if [[ ! -x .venv/bin/python || ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
  echo "vkvol setup: creating the virtualenv .venv"
  python3 -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -r "$requirements"
  .venv/bin/python -m pip install -q --no-deps -e .
  echo "$want" >"$stamp"
fi
