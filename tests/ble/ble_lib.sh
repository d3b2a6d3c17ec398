# Shared by the BLE tests (sourced): a private dbus-daemon started here, the stand-in BlueZ
# (fake_bluez.py) on it, and marg-recv pointed at it through DBUS_SYSTEM_BUS_ADDRESS.
# Expects MARG_RECV, STREAM (node-sim's binary output, made by the ble_stream fixture),
# SIM_CSV (node-sim's --out of the same run), CSV_COMPARE, BLE_PYTHON in the environment.
source "$(dirname "$0")/../stream/e2e_lib.sh"
HERE=$(cd "$(dirname "$0")" && pwd)

"$BLE_PYTHON" -c 'import dbus, gi.repository.GLib' 2>/dev/null ||
  fail "$BLE_PYTHON lacks python3-dbus / python3-gi: run tools/deps.sh's marg_install_deps"
need dbus-daemon
[ -s "$STREAM" ] || fail "no node-sim stream at $STREAM (the ble_stream fixture makes it)"

# start_bus: a private bus (session configuration: anyone may own any name) at $T/bus.
start_bus() {
  dbus-daemon --session --address="unix:path=$T/bus" --nofork --print-address=1 >"$T/bus.addr" 2>"$T/dbus.err" &
  PIDS+=($!)
  wait_for 10 test -s "$T/bus.addr" || fail "dbus-daemon did not start"
  BUS=$(head -n 1 "$T/bus.addr")
  export DBUS_SYSTEM_BUS_ADDRESS=$BUS
}

# start_bluez ARGS...: the stand-in BlueZ, once it owns org.bluez; its log is $T/bluez.log.
start_bluez() {
  "$BLE_PYTHON" "$HERE/fake_bluez.py" --bus "$BUS" --log "$T/bluez.log" --ready "$T/bluez.ready" "$@" \
    2>"$T/bluez.err" &
  PIDS+=($!)
  wait_for 10 test -s "$T/bluez.ready" || fail "the stand-in BlueZ did not start"
}

# ble_field FILE KEY: KEY's value on marg-recv's BLE summary line ("ble X: state=... k=v").
ble_field() { grep -E "marg-recv: ble [^ ]+: state=" "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
# sent KEY: the stand-in's last "SENT notifications=N bytes=B".
sent() { grep "^SENT" "$T/bluez.log" | tail -n 1 | tr ' ' '\n' | sed -n "s/^$1=//p"; }

# Frame k of node-sim's header-only stream is bytes [1 + 27k, 28 + 27k) (a leading 0x00).
FRAME=27
