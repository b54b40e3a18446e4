#!/usr/bin/env bash
# Installs the Debian 12 packages henav needs, only those missing (no other downloads).
set -euo pipefail
packages=(build-essential cmake pkg-config
          libeigen3-dev liboctomap-dev libfcl-dev libnlopt-dev libnlopt-cxx-dev
          libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
          python3-numpy)
if [[ "${1:-}" == "--with-clang" ]]; then packages+=(clang-14 libclang-rt-14-dev); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "henav: installing ${missing[*]}" >&2
  sudo_cmd=""
  if [[ $(id -u) -ne 0 ]]; then sudo_cmd="sudo"; fi
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
