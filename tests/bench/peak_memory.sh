#!/usr/bin/env bash
# Peak memory (max RSS, /usr/bin/time -v) of the 5-minute conversion against its inputs' size,
# and its fastest wall time (issue 14: peak memory below 10x the input files).
#
#   tests/bench/peak_memory.sh ODORU INPUTS [DATA] [RUNS]
#
# ODORU: the odoru executable; INPUTS: the folder odoru_make_long_inputs wrote (perfume_x9.bvh);
# DATA: the shared data folder (default ../shared/data); RUNS: conversions (default 3). The
# conversion is tests/bench/whole_process.mjs's: perfume_x9.bvh onto hatsune_miku.pmx, happy.
set -eu
odoru=$1 inputs=$2 data=${3:-../shared/data} runs=${4:-3}
bvh=$inputs/perfume_x9.bvh
pmx=$data/mmd/MMD-Blender__blender_mmd_tools__hatsune_miku.pmx
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
best_s="" max_kb=0
for ((i = 0; i < runs; ++i)); do
  /usr/bin/time -v "$odoru" convert "$bvh" --model "$pmx" --style happy -o "$out/x9.vmd" --force -q \
    2>"$out/time.txt"
  kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$out/time.txt")
  wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$out/time.txt")  # m:ss.ss
  s=$(echo "$wall" | awk -F: '{ if (NF == 3) print $1 * 3600 + $2 * 60 + $3; else print $1 * 60 + $2 }')
  [ "$kb" -gt "$max_kb" ] && max_kb=$kb
  if [ -z "$best_s" ] || awk "BEGIN { exit !($s < $best_s) }"; then best_s=$s; fi
done
bvh_bytes=$(stat -c %s "$bvh")
pmx_bytes=$(stat -c %s "$pmx")
awk -v kb="$max_kb" -v b="$bvh_bytes" -v p="$pmx_bytes" -v s="$best_s" -v n="$runs" 'BEGIN {
  in_bytes = b + p; rss = kb * 1024
  printf "inputs: perfume_x9.bvh %d + hatsune_miku.pmx %d = %d bytes (%.2f MB)\n", b, p, in_bytes, in_bytes / 1e6
  printf "max RSS: %d KiB (%.1f MB) = %.1fx the inputs (target below 10x: %.1f MB)\n", kb, rss / 1e6, rss / in_bytes, 10 * in_bytes / 1e6
  printf "fastest wall time of %d: %.2f s\n", n, s
}'
