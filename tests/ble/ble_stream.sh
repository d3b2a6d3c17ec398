#!/usr/bin/env bash
# The ble tests' fixture: node-sim's binary stream (and its --out) over the first 1200
# samples of the bundled recording (the tests replay at most 300 frames; a short input keeps
# the sanitizer build quick).
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: ble_stream.sh NODE_SIM RECORDING STREAM_OUT SIM_CSV_OUT" >&2; exit 2; }
node_sim=$1 rec=$2 stream=$3 csv=$4
short="${stream%.bin}.csv.gz"
rm -f "$stream" "$csv"  # the serial sink writes over an existing file without truncating it
{ zcat "$rec" || true; } | head -n 1201 | gzip -1 >"$short"  # zcat stops on SIGPIPE
"$node_sim" --recording "$short" --serial "$stream" --out "$csv"
size=$(stat -c %s "$stream")
[ "$size" -eq $((1 + 1200 * 27)) ] || { echo "ble_stream.sh: $stream has $size bytes, want $((1 + 1200 * 27))" >&2; exit 1; }
echo "ble_stream.sh: $stream: 1200 frames, $size bytes"
