#!/usr/bin/env bash
# Clear errors after a timeout, exit status 1: a device that never appears; a device whose
# GATT has neither service; no org.bluez on the bus at all; a powered-off adapter.
source "$(dirname "$0")/ble_lib.sh"
start_bus

# No BlueZ on the bus.
rc=0; "$MARG_RECV" --ble MARG-1 --ble-timeout 1 2>"$T/none.err" || rc=$?
expect_eq "$rc" 1 "exit status without org.bluez"
grep -q "org.bluez is not on the system bus" "$T/none.err" || fail "no clear message without org.bluez"

start_bluez --never-appear
rc=0; "$MARG_RECV" --ble MARG-404 --ble-timeout 1 2>"$T/recv.err" || rc=$?
expect_eq "$rc" 1 "exit status for a device that never appears"
grep -q "stopped (error)" "$T/recv.err" || fail "not stopped as an error"
grep -q "ble MARG-404: ble: device 'MARG-404' not found within 1 s" "$T/recv.err" || fail "no clear message"
grep -q "^CALL StartDiscovery" "$T/bluez.log" || fail "it did not scan"
grep -q "^CALL StopDiscovery" "$T/bluez.log" || fail "it did not stop scanning"
expect_eq "$(ble_field "$T/recv.err" state)" failed state
kill "${PIDS[-1]}"; wait "${PIDS[-1]}" 2>/dev/null || true

# A device without the Nordic UART or HM-10 service (a battery service only).
rm -f "$T/bluez.ready"
start_bluez --profile none
rc=0; "$MARG_RECV" --ble MARG-1 --ble-timeout 1 2>"$T/nogatt.err" || rc=$?
expect_eq "$rc" 1 "exit status without a UART service"
grep -q "no Nordic UART Service (6E400001-…) or HM-10 (FFE0) service" "$T/nogatt.err" || fail "no clear message (GATT)"
kill "${PIDS[-1]}"; wait "${PIDS[-1]}" 2>/dev/null || true

rm -f "$T/bluez.ready"
start_bluez --powered 0
rc=0; "$MARG_RECV" --ble MARG-1 --ble-timeout 1 2>"$T/off.err" || rc=$?
expect_eq "$rc" 1 "exit status with the adapter off"
grep -q "is powered off" "$T/off.err" || fail "no clear message (powered off)"
echo "PASS: no BlueZ, device never appears, no UART service, adapter off: clear errors, exit 1"
