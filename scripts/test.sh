#!/usr/bin/env bash
# Install what is missing, build henav with its tests, and run them.
#   scripts/test.sh               Release build in ./build, the default ctest suite (all but `slow`)
#   scripts/test.sh --sanitize    Clang 14, ASan + UBSan, shared libraries, unit tests, in ./build-asan
#   scripts/test.sh --tsan        Clang 14, ThreadSanitizer, only the Pipeline tests (threads), in ./build-tsan
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc)"
if [[ "${1:-}" == "--sanitize" ]]; then
  ./scripts/install-deps.sh --with-clang
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
        -DHENAV_SANITIZE="address;undefined" -DBUILD_SHARED_LIBS=ON \
        -DHENAV_BUILD_BENCHMARKS=OFF -DHENAV_BUILD_CLI=ON >/dev/null
  cmake --build build-asan -j"$jobs"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir build-asan -L unit --output-on-failure --no-tests=error -j"$jobs"
elif [[ "${1:-}" == "--tsan" ]]; then
  ./scripts/install-deps.sh --with-clang
  cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
        -DHENAV_SANITIZE=thread -DHENAV_BUILD_TESTS=ON \
        -DHENAV_BUILD_BENCHMARKS=OFF -DHENAV_BUILD_CLI=OFF >/dev/null
  cmake --build build-tsan -j"$jobs" --target henav_pipeline_tests
  # The threaded tests that exercise locking; the real-time closed loop is too slow under TSan.
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    build-tsan/tests/unit/pipeline/henav_pipeline_tests \
    --gtest_filter='Pipeline.Concurrent*:Pipeline.StopRestart*:Pipeline.ModesAndBadInputs'
else
  ./scripts/install-deps.sh
  # Options are explicit: scripts/run.sh configures the same folder without tests.
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DHENAV_BUILD_TESTS=ON -DHENAV_BUILD_CLI=ON \
        -DHENAV_BUILD_BENCHMARKS=ON >/dev/null
  cmake --build build -j"$jobs"
  ctest --test-dir build -LE slow --output-on-failure --no-tests=error -j"$jobs"
fi
