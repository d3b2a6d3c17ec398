#!/usr/bin/env bash
# The link drops in the middle of frame 50 (after byte 1 + 50·27 + 13) and the node sends
# 270 bytes (10 frames) while it is down; marg-recv reconnects (one reconnect, one
# disconnect counted), and the two frame pieces around the outage make one bad chunk. Of
# 300 frames: 0–49 and 61–299 decoded (289), one gap of 11 lost (50–60), nothing else.
source "$(dirname "$0")/ble_lib.sh"
start_bus
start_bluez --stream "$STREAM" --bytes $((1 + 300 * FRAME)) --address C0:FF:EE:00:00:01 \
  --drop-at $((1 + 50 * FRAME + 13)) --skip $((10 * FRAME))
"$MARG_RECV" --ble c0:ff:ee:00:00:01 --ble-timeout 10 --frames 289 --duration 60 --out "$T/recv.csv" \
  2>"$T/recv.err" || fail "marg-recv failed"
grep -q "stopped (frames)" "$T/recv.err" || fail "marg-recv did not stop after 289 frames"
expect_eq "$(field "$T/recv.err" frames)" 289 frames
expect_eq "$(field "$T/recv.err" gaps)" 1 gaps
expect_eq "$(field "$T/recv.err" lost)" 11 lost
expect_eq "$(( $(field "$T/recv.err" crc_errors) + $(field "$T/recv.err" malformed) ))" 1 "bad chunks"
expect_eq "$(ble_field "$T/recv.err" disconnects)" 1 disconnects
expect_eq "$(ble_field "$T/recv.err" reconnects)" 1 reconnects
expect_eq "$(ble_field "$T/recv.err" connects)" 2 connects
expect_eq "$(grep -c '^CALL Connect' "$T/bluez.log")" 2 "Connect calls"
expect_eq "$(ble_field "$T/recv.err" notifications)" "$(sent notifications)" "notifications received = sent"
expect_eq "$(ble_field "$T/recv.err" notify_bytes)" $((300 * FRAME + 1 - 10 * FRAME)) "bytes received"
"$CSV_COMPARE" "$SIM_CSV" "$T/recv.csv" --tol 1e-6 --subset | tee "$T/compare.log"
echo "PASS: disconnect mid-frame, reconnect; 289 frames, 1 gap of 11, 1 bad chunk"
