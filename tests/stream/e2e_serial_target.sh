#!/usr/bin/env bash
# node-sim's --serial takes only a device: a socat pty carries the stream, while a mistyped
# path is refused and not created, and an existing regular file is refused and left as it
# was; --serial-file writes the same bytes into a file.
source "$(dirname "$0")/e2e_lib.sh"
start_socat
cat "$T/a" > "$T/pty.bin" &
PIDS+=($!)
"$NODE_SIM" --recording "$RECORDING" --serial "$T/b" 2>"$T/pty.err" || fail "node-sim --serial pty failed"
"$NODE_SIM" --recording "$RECORDING" --serial-file "$T/out.bin" 2>"$T/file.err" || fail "node-sim --serial-file failed"
size=$(stat -c %s "$T/out.bin")
[ "$size" -gt 100000 ] || fail "--serial-file wrote only $size bytes"
wait_for 20 test "$(stat -c %s "$T/pty.bin")" -ge "$size" || fail "the pty delivered $(stat -c %s "$T/pty.bin") of $size bytes"
cmp "$T/pty.bin" "$T/out.bin" || fail "pty and file streams differ"

rc=0; "$NODE_SIM" --recording "$RECORDING" --serial "$T/ttyUSB0" 2>"$T/typo.err" || rc=$?
[ "$rc" -ne 0 ] || fail "a missing device path was accepted"
[ ! -e "$T/ttyUSB0" ] || fail "a missing device path was created"
grep -q "not-found" "$T/typo.err" || fail "no reason given: $(cat "$T/typo.err")"

printf 'keep' > "$T/regular"
rc=0; "$NODE_SIM" --recording "$RECORDING" --serial "$T/regular" 2>"$T/reg.err" || rc=$?
[ "$rc" -ne 0 ] || fail "a regular file was accepted as --serial"
grep -q "not a device" "$T/reg.err" || fail "no reason given: $(cat "$T/reg.err")"
expect_eq "$(cat "$T/regular")" "keep" "the regular file's content"
echo "PASS: pty stream = file stream ($size bytes); missing path refused, not created; regular file refused"
