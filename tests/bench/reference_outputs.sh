#!/usr/bin/env bash
# Byte-identity guard for changes that must not move a single output byte (memory, speed work).
#
#   tests/bench/reference_outputs.sh ODORU DATA OUTDIR [LONG_BVH]
#   cmp-compare two such folders:   tests/bench/reference_outputs.sh --compare DIR_A DIR_B
#
# ODORU is an odoru executable, DATA the shared data folder (../shared/data), OUTDIR a new folder.
# Converts every BVH in DATA/bvh and samples/{dance,natural}.bvh onto the default skeleton, onto
# hatsune_miku.pmx and onto every PMD in DATA/mmd, each with --style happy and --style none; one of
# them also with --threads 1 and --threads 2; every VMD in DATA onto hatsune_miku (plain, happy, and
# sized from sample_model with --source-model); and
# LONG_BVH (e.g. perfume_x9.bvh from odoru_make_long_inputs) as tests/bench/whole_process.mjs does,
# and with --keys dense.
# A conversion that fails leaves its exit code and messages in NAME.err, compared as well.
set -u

if [ "${1:-}" = "--compare" ]; then
  a=$2 b=$3 n=0 differ=0
  for f in "$a"/*; do
    name=$(basename "$f")
    n=$((n + 1))
    if ! cmp -s "$f" "$b/$name"; then
      echo "DIFFERS: $name"
      differ=$((differ + 1))
    fi
  done
  # A file only in B is a difference too.
  for f in "$b"/*; do
    [ -e "$a/$(basename "$f")" ] || { echo "ONLY IN $b: $(basename "$f")"; differ=$((differ + 1)); }
  done
  echo "$n compared, $differ differ"
  [ "$differ" -eq 0 ]
  exit
fi

odoru=$1 data=$2 out=$3 long=${4:-}
repo=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$out"
miku=$data/mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx

run() {  # run NAME ARGS...: writes OUTDIR/NAME.vmd, or OUTDIR/NAME.err when the conversion fails
  local name=$1
  shift
  "$odoru" convert "$@" -o "$out/$name.vmd" --force -q >"$out/$name.err" 2>&1
  local status=$?
  if [ "$status" -ne 0 ]; then
    echo "exit $status" >>"$out/$name.err"
    rm -f "$out/$name.vmd"
  else
    rm -f "$out/$name.err"
  fi
}

bvhs=("$data"/bvh/*.bvh "$repo/samples/dance.bvh" "$repo/samples/natural.bvh")
for bvh in "${bvhs[@]}"; do
  base=$(basename "$bvh" .bvh)
  for style in happy none; do
    run "${base}__default__$style" "$bvh" --style "$style"
    run "${base}__miku__$style" "$bvh" --model "$miku" --style "$style"
    for pmd in "$data"/mmd/*.pmd; do
      run "${base}__$(basename "$pmd" .pmd)__$style" "$bvh" --model "$pmd" --style "$style"
    done
  done
done
for threads in 1 2; do
  run "dance__miku__happy__threads$threads" "$repo/samples/dance.bvh" --model "$miku" \
      --style happy --threads "$threads"
done
sample_model=$data/mmd/miu200521358__mlib_go__sample_model.pmx
while IFS= read -r -d '' vmd; do
  base=$(basename "$vmd" .vmd)
  run "${base}__miku" "$vmd" --model "$miku"
  # Retargeted like a capture, the other bones passed through by name (styled; sized).
  run "${base}__miku__happy" "$vmd" --model "$miku" --style happy
  run "${base}__sample_model_to_miku" "$vmd" --source-model "$sample_model" --model "$miku"
done < <(find "$data" -name '*.vmd' -print0 | sort -z)
if [ -n "$long" ]; then
  run "$(basename "$long" .bvh)__miku__happy" "$long" --model "$miku" --style happy
  run "$(basename "$long" .bvh)__miku__happy__dense" "$long" --model "$miku" --style happy --keys dense
fi
echo "$(ls "$out" | wc -l) outputs in $out"
