#!/usr/bin/env bash
# An HM-10 module (service FFE0, one characteristic FFE1 that notifies and takes writes
# without response), known to BlueZ from before (no scan needed), by address; a second run
# against a NUS bridge whose vendor put the notify role on …0002 and the write role on
# …0003: the roles go by the properties.
source "$(dirname "$0")/ble_lib.sh"
start_bus
start_bluez --stream "$STREAM" --bytes $((1 + 200 * FRAME)) --profile hm10 --cached --address 00:15:83:00:AB:CD
"$MARG_RECV" --ble 00:15:83:00:ab:cd --frames 200 --duration 60 --send-hex "a5 5a" 2>"$T/recv.err" ||
  fail "marg-recv failed (HM-10)"
expect_eq "$(field "$T/recv.err" frames)" 200 "frames (HM-10)"
for k in crc_errors malformed gaps lost; do expect_eq "$(field "$T/recv.err" $k)" 0 "$k (HM-10)"; done
expect_eq "$(ble_field "$T/recv.err" profile)" HM-10 profile
grep -q "^CALL StartNotify /org/bluez/hci0/dev_00_15_83_00_AB_CD/service000c/char000d" "$T/bluez.log" ||
  fail "did not subscribe to FFE1"
expect_eq "$(grep '^WRITE' "$T/bluez.log")" "WRITE /org/bluez/hci0/dev_00_15_83_00_AB_CD/service000c/char000d type=command a55a" \
  "HM-10 downlink write"
grep -q "^CALL StartDiscovery" "$T/bluez.log" && fail "scanned for a device BlueZ already knew"
kill "${PIDS[-1]}"; wait "${PIDS[-1]}" 2>/dev/null || true

rm -f "$T/bluez.ready" "$T/bluez.log"
start_bluez --stream "$STREAM" --bytes $((1 + 100 * FRAME)) --profile nus-swapped
"$MARG_RECV" --ble MARG-1 --frames 100 --duration 60 --send-hex 07 2>"$T/swap.err" || fail "marg-recv failed (swapped)"
expect_eq "$(field "$T/swap.err" frames)" 100 "frames (swapped NUS)"
grep -q "^CALL StartNotify .*/char000d" "$T/bluez.log" || fail "did not subscribe to the notifying …0002"
grep -q "^WRITE .*/char0010 type=command 07" "$T/bluez.log" || fail "did not write to …0003"
echo "PASS: HM-10 by address (200 frames, downlink on FFE1); NUS with swapped roles (100 frames)"
