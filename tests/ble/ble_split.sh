#!/usr/bin/env bash
# Nordic UART Service, found by name after a scan: 300 frames (8101 bytes) arrive as 406
# notifications of at most 20 bytes, frames cut anywhere; all reassembled, none lost, the
# quaternions equal to node-sim's; a 45-byte downlink goes out as write-without-response
# in 20-byte pieces, in order.
source "$(dirname "$0")/ble_lib.sh"
start_bus
start_bluez --stream "$STREAM" --bytes $((1 + 300 * FRAME)) --name MARG-7 --profile nus
DOWN=000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f202122232425262728292a2b2c
"$MARG_RECV" --ble MARG-7 --ble-timeout 10 --frames 300 --duration 60 --send-hex "$DOWN" \
  --out "$T/recv.csv" 2>"$T/recv.err" || fail "marg-recv failed"
grep -q "stopped (frames)" "$T/recv.err" || fail "marg-recv did not stop after 300 frames"
expect_eq "$(field "$T/recv.err" frames)" 300 frames
for k in crc_errors malformed gaps lost resyncs; do expect_eq "$(field "$T/recv.err" $k)" 0 "$k"; done
expect_eq "$(field "$T/recv.err" bytes)" 8101 bytes
expect_eq "$(ble_field "$T/recv.err" profile)" NUS profile
expect_eq "$(ble_field "$T/recv.err" notifications)" 406 "notifications (8101 B / 20)"
expect_eq "$(ble_field "$T/recv.err" notifications)" "$(sent notifications)" "notifications received = sent"
expect_eq "$(ble_field "$T/recv.err" notify_bytes)" "$(sent bytes)" "bytes received = sent"
expect_eq "$(ble_field "$T/recv.err" connects)" 1 connects
grep -q "^CALL SetDiscoveryFilter Transport=le" "$T/bluez.log" || fail "no LE discovery filter"
grep -q "^CALL StartDiscovery" "$T/bluez.log" || fail "no scan"
# The downlink: three writes (20 + 20 + 5 bytes) on the write characteristic (…0002), type command.
grep "^WRITE" "$T/bluez.log" >"$T/writes"
expect_eq "$(wc -l <"$T/writes")" 3 "WriteValue calls"
expect_eq "$(awk '{print $2}' "$T/writes" | sort -u)" "/org/bluez/hci0/dev_C0_FF_EE_00_00_01/service000c/char000d" \
  "written characteristic (the one with write-without-response)"
expect_eq "$(awk '{print $3}' "$T/writes" | sort -u)" "type=command" "write type"
expect_eq "$(awk '{printf "%s", $4}' "$T/writes")" "$DOWN" "downlink bytes, in order"
expect_eq "$(awk '{print length($4) / 2}' "$T/writes" | tr '\n' ' ')" "20 20 5 " "write sizes"
expect_eq "$(ble_field "$T/recv.err" writes)" 3 "writes counted"
expect_eq "$(ble_field "$T/recv.err" write_bytes)" 45 "write bytes counted"
rows=$(node_field "$T/recv.err" 1 rows)
[ "$rows" -gt 0 ] || fail "no initialised rows"
"$CSV_COMPARE" "$SIM_CSV" "$T/recv.csv" --tol 1e-6 --subset | tee "$T/compare.log"
grep -q "^CALL Disconnect" "$T/bluez.log" || fail "marg-recv did not disconnect at the end"
echo "PASS: NUS, 300 frames over 406 notifications, $rows rows equal to node-sim's, 45 B downlink in 3 writes"
