#!/usr/bin/env bash
# The main job: install what is missing, build henav, and run one closed-loop navigation trial in the
# seeded `room` world with the HE-Nav method. It writes the trial record and its picture, and prints
# the summary table. Outputs go to ./out (override with HENAV_OUT). Extra arguments go to `henav sim`
# (e.g. --seeds 1-10 --method henav,ego --jobs 2). Exit code: 0 when the trial reached the goal,
# 3 when it did not (docs/cli.md).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DHENAV_BUILD_CLI=ON >/dev/null
cmake --build build -j"$(nproc)" --target henav_cli
out="${HENAV_OUT:-out}"
mkdir -p "$out"
./build/src/cli/henav sim --world room --seeds 1 --method henav --out "$out/trials.jsonl" --svg "$out" "$@"
