#!/usr/bin/env bash
# Runs the libFuzzer targets one after another, each from its seed corpus with its dictionary and a
# maximum input length suited to its format, and prints libFuzzer's final figures.
#   tests/fuzz/run_fuzzers.sh BUILD_DIR [RUNS] [TARGET...]
# BUILD_DIR is a clang build with -DSTACOM_BUILD_FUZZERS=ON (tests/fuzz/CMakeLists.txt). New inputs go to
# ${STACOM_FUZZ_OUT:-tests/fuzz/corpus_out}/<target>/ (not committed); crash artifacts and libFuzzer's whole
# log to BUILD_DIR/fuzz-artifacts/<target>/.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: run_fuzzers.sh BUILD_DIR [RUNS] [TARGET...]}
runs=${2:-1000000}
shift $(( $# < 2 ? $# : 2 ))
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(weights obj gltf glb trajectory contacts affordance body)

for target in "${targets[@]}"; do
  case $target in
    obj) dict=obj.dict max_len=4096 ;;
    gltf | glb) dict=gltf.dict max_len=16384 ;;
    body) dict=npz.dict max_len=32768 ;;
    *) dict=npz.dict max_len=8192 ;;
  esac
  out=${STACOM_FUZZ_OUT:-$here/corpus_out}/$target
  artifacts=$build/fuzz-artifacts/$target
  mkdir -p "$out" "$artifacts"
  echo "== fuzz_$target: $runs runs, -max_len=$max_len, -dict=$dict"
  "$build/tests/fuzz/fuzz_$target" -runs="$runs" -max_len="$max_len" -dict="$here/$dict" -timeout=10 \
    -rss_limit_mb=2048 -malloc_limit_mb=512 -print_final_stats=1 -artifact_prefix="$artifacts/" \
    "$out" "$here/corpus/$target" 2>&1 | tee "$artifacts/fuzz.log" | grep -E "^(#[0-9]+[[:space:]]+(INITED|DONE)|stat::|==[0-9]+==ERROR|SUMMARY|fuzz [a-z]+:)|INFO: seed corpus|Done [0-9]+ runs" ||
    echo "fuzz_$target stopped early: see $artifacts"
done
