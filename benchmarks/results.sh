#!/usr/bin/env bash
# Reproduce the numbers and figures of docs/results.md with the shipped agent (about 10 minutes on 2 cores).
#   bash benchmarks/results.sh [OUT]      (default OUT: ./whipple-rl-results)
set -euo pipefail
OUT="${1:-whipple-rl-results}"
mkdir -p "$OUT"
# T(v) on the benchmark path (once around) and on random part-4 paths (30 s, 5 per speed), 21 speeds,
# the shipped agent and the LQR baseline side by side
whipple-rl evaluate --policy pretrained,lqr --paths benchmark,random --speeds 2:7:0.25 --n-random 5 \
    --seed 0 --out "$OUT/sweep" --no-progress
# the demo's three speeds and the three target speeds on the benchmark path
whipple-rl evaluate --policy pretrained --paths benchmark --speeds 2,4.25,4.5,7 --out "$OUT/targets" --no-progress
# one ride in detail at 4 m/s (roll, steer, curvature; trajectory with preview points)
whipple-rl ride --policy pretrained --path benchmark --speed 4 --out "$OUT/ride4"
# SHAP explanation on the slalom at 4 m/s (paper 5.5)
whipple-rl explain --policy pretrained --speed 4 --out "$OUT/explain"
echo "results in $OUT"
