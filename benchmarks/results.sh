#!/usr/bin/env bash
# Reproduce the numbers and figures of docs/results.md with the shipped agents (about 20 minutes on 2 cores).
#   bash benchmarks/results.sh [OUT]      (default OUT: ./whipple-rl-results)
set -euo pipefail
OUT="${1:-whipple-rl-results}"
mkdir -p "$OUT"
# T(v) on the benchmark path (once around) and on random part-4 paths (30 s, 5 per speed), 21 speeds,
# the shipped agents (pretrained: relcurv residual; pretrained-prop: the paper's prop) and the LQR baseline
whipple-rl evaluate --policy pretrained,pretrained-prop,lqr --paths benchmark,random --speeds 2:7:0.25 --n-random 5 \
    --seed 0 --out "$OUT/sweep" --no-progress
# the demo's three speeds and the three target speeds on the benchmark path
whipple-rl evaluate --policy pretrained,pretrained-prop --paths benchmark --speeds 2,4.25,4.5,7 --out "$OUT/targets" \
    --no-progress
# one ride in detail at 4 m/s (roll, steer, curvature; trajectory with preview points), per agent
whipple-rl ride --policy pretrained --path benchmark --speed 4 --out "$OUT/ride4"
whipple-rl ride --policy pretrained-prop --path benchmark --speed 4 --out "$OUT/ride4-prop"
# SHAP explanation on the slalom at 4 m/s (paper 5.5), per agent
whipple-rl explain --policy pretrained --speed 4 --out "$OUT/explain"
whipple-rl explain --policy pretrained-prop --speed 4 --out "$OUT/explain-prop"
echo "results in $OUT"
