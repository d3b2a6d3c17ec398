#!/usr/bin/env bash
# Usage: cv_reproducible.sh MARG_TUNE EXCERPT.csv.gz [full|small]
# Two names of two BROAD groups for the same 70 s: a leave-one-group-out CV with two folds.
# Runs `marg-tune cv` twice (1 and 2 threads) and requires byte-identical reports that hold
# the tables the docs are built from.
set -euo pipefail
tune="$1"
excerpt="$(realpath "$2")"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/d"
ln -s "$excerpt" "$tmp/d/01_undisturbed_slow_rotation_A.csv.gz"
ln -s "$excerpt" "$tmp/d/06_undisturbed_fast_rotation_A.csv.gz"
if [ "${3:-full}" = small ]; then
  args=(cv --filter agof --grid beta=0.005,0.02 --sweeps 1 "$tmp/d")
else
  args=(cv --filter agof --grid beta=0.005,0.02 --grid rest_gyro=0,0.035 --sweeps 2 "$tmp/d")
fi
"$tune" "${args[@]}" --jobs 1 >"$tmp/a.md" 2>"$tmp/a.err"
"$tune" "${args[@]}" --jobs 2 >"$tmp/b.md" 2>"$tmp/b.err"
cmp "$tmp/a.md" "$tmp/b.md" || { diff "$tmp/a.md" "$tmp/b.md"; exit 1; }
for want in "Output on all trials (the product default)" "| BROAD without slow rotation |" \
            "| 01_undisturbed_slow_rotation_A | slow rotation |" "**BROAD, all 2**"; do
  grep -qF -- "$want" "$tmp/a.md" || { echo "missing: $want"; cat "$tmp/a.md"; exit 1; }
done
cat "$tmp/a.md"
