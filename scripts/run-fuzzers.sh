#!/usr/bin/env bash
# Runs every libFuzzer target of build/fuzz (the fuzz preset) for FUZZ_SECONDS each, one after the
# other, on a scratch copy of its seed corpus (tests/fuzz/corpus/<name>) with its dictionary, so
# that new corpus entries never land in the git tree. Crashes, leaks and timeouts are written to
# build/fuzz/artifacts/, each run's output to build/fuzz/logs/; fails when any target found one.
# First each target replays its saved findings (tests/fuzz/regressions/<name>/), which must pass
# (ctest replays them too, and the seed corpus, with plain builds of the targets: fuzz_replay_*).
# Last, the ingest property test runs with many more seeds than ctest's.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${FUZZ_SECONDS:-60}
build=build/fuzz
mkdir -p "$build/artifacts" "$build/logs"
failed=()
for source in tests/fuzz/*_fuzz.cc; do
  target=$(basename "$source" .cc)
  name=${target%_fuzz}
  corpus=$build/corpus/$name
  rm -rf "$corpus"
  mkdir -p "$corpus"
  cp tests/fuzz/corpus/"$name"/* "$corpus"/
  options=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
           -artifact_prefix="$build/artifacts/$target-")
  [ -f "tests/fuzz/$target.dict" ] && options+=(-dict="tests/fuzz/$target.dict")
  log=$build/logs/$target.log
  regressions=(tests/fuzz/regressions/"$name"/*)
  if [ -e "${regressions[0]}" ] && ! "$build/tests/fuzz/$target" "${regressions[@]}" >"$log" 2>&1; then
    echo "$target: a saved regression input fails again, see $log" >&2
    failed+=("$target")
    continue
  fi
  if "$build/tests/fuzz/$target" "${options[@]}" "$corpus" >"$log" 2>&1; then
    runs=$(awk '/^stat::number_of_executed_units/ {print $2}' "$log")
    echo "$target: $runs runs in $seconds s, no findings"
  else
    echo "$target: FAILED, see $log" >&2
    tail -n 40 "$log" >&2
    failed+=("$target")
  fi
done
# The ingest property test (a random client against the service, tests/service/
# session_ingest_property_test.cc) with 10 seeds a fuzzing second, from the release build.
property=build/release/tests/service_tests
if [ -x "$property" ]; then
  seeds=$((seconds * 10))
  if PEDONAV_INGEST_PROPERTY_SEEDS=$seeds "$property" --gtest_filter='SessionIngestProperty*' \
      >"$build/logs/ingest_property.log" 2>&1; then
    echo "ingest property: $seeds seeds, no findings"
  else
    echo "ingest property: FAILED, see $build/logs/ingest_property.log" >&2
    grep -m 20 -A 6 Failure "$build/logs/ingest_property.log" >&2 || true
    failed+=(ingest_property)
  fi
else
  echo "ingest property: skipped, $property is not built (make test builds it)"
fi
[ ${#failed[@]} -eq 0 ] || { echo "fuzz findings in: ${failed[*]}" >&2; exit 1; }
