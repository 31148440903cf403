#!/usr/bin/env bash
# The sanitizer and fuzzing stages, which tests/run.sh runs when CI=true: the
# whole suite under ASan+UBSan, the service tests under TSan (CMakePresets.json), and each
# libFuzzer target of tests/fuzz for FUZZ_SECONDS (default 45) on its seed corpus. Prints
# each stage's time, and per fuzz target its executions, executions per second and
# coverage. STAGES="asan tsan fuzz" (default: all) picks stages.
set -euo pipefail
cd "$(dirname "$0")/.."

fuzz_seconds=${FUZZ_SECONDS:-45}
stages=${STAGES:-asan tsan fuzz}
stage_start=0
begin() { stage_start=$SECONDS; echo "[ci-stages] $1"; }
end() { echo "[ci-stages] $1 took $((SECONDS - stage_start)) s"; }

for stage in $stages; do
  case "$stage" in
    asan)
      begin "ASan+UBSan: the whole suite"
      cmake --preset asan-ubsan > /dev/null
      cmake --build --preset asan-ubsan -j2
      ctest --preset asan-ubsan
      end asan
      ;;
    tsan)
      begin "TSan: the service tests"
      cmake --preset tsan > /dev/null
      cmake --build --preset tsan -j2
      ctest --preset tsan
      end tsan
      ;;
    fuzz)
      begin "libFuzzer: ${fuzz_seconds} s per target"
      cmake --preset fuzz > /dev/null
      cmake --build --preset fuzz -j2
      for target in wire_fuzz checkpoint_fuzz config_file_fuzz; do
        corpus_name=${target%_fuzz}
        [ "$corpus_name" = config_file ] && corpus_name=config
        work=$(mktemp -d)
        cp -r "tests/fuzz/corpus/$corpus_name/." "$work/"
        # The fuzzer's own summary (stat::number_of_executed_units, cov) is on stderr.
        "build-fuzz/tests/fuzz/$target" -max_total_time="$fuzz_seconds" -print_final_stats=1 \
          -rss_limit_mb=1024 -max_len=65536 "$work" 2> "$work.log" || {
          tail -n 40 "$work.log"
          echo "[ci-stages] $target found a failure (above)"
          exit 1
        }
        runs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$work.log" | grep -oE '[0-9]+$')
        cov=$(grep -oE 'cov: [0-9]+' "$work.log" | tail -n 1 | grep -oE '[0-9]+$')
        echo "[ci-stages] $target: $runs executions in ${fuzz_seconds} s" \
          "($((runs / fuzz_seconds))/s), coverage $cov edges"
        rm -rf "$work" "$work.log"
      done
      end fuzz
      ;;
    *) echo "[ci-stages] unknown stage $stage" >&2; exit 2 ;;
  esac
done
