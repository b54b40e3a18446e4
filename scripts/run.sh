#!/usr/bin/env bash
# The main job: install what is missing, build henav, and run it on a built-in cluttered world.
# Outputs go to ./out (override with HENAV_OUT). Extra arguments go to `henav demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DHENAV_BUILD_CLI=ON >/dev/null
cmake --build build -j"$(nproc)" --target henav_cli
out="${HENAV_OUT:-out}"
mkdir -p "$out"
./build/src/cli/henav demo --world room --seed 1 --out "$out" "$@"
