#!/usr/bin/env bash
# Commands through a QEMU image's UART RX (mps2-an386: the CMSDK UART0 RX interrupt into the
# node's ring, read one byte at a time by the node): `info`, `cal gyro`, `cal store`, then
# `reboot` (the node is built anew on the same storage, as a reset would) and `info` again,
# which must report the stored calibration. The commands are text lines on QEMU's serial
# input (-serial stdio, stdin from a file: all of them arrive at once, and wait in the ring);
# the replies are text lines between the binary frames of the stream.
set -euo pipefail
: "${MARG_ARM_BUILD_DIR:?}" "${MARG_QEMU_WORK:?}"
W=$MARG_QEMU_WORK/commands
mkdir -p "$W"
fail() { echo "FAIL: $*" >&2; exit 1; }
# rec_3s.bin: 3 s of BROAD's still start (qemu.prepare_recordings).
printf '1 info\n2 cal gyro 1\n3 cal store\n4 reboot\n5 info\n6 counters\n' > "$W/in.txt"
timeout 120 qemu-system-arm -M mps2-an386 -display none -monitor none -serial stdio \
  -icount shift=0 -semihosting-config "enable=on,target=native,arg=marg,arg=node,arg=$MARG_QEMU_WORK/rec_3s.bin" \
  -kernel "$MARG_ARM_BUILD_DIR/marg-an386.elf" < "$W/in.txt" > "$W/out.bin" 2> "$W/err.txt" \
  || fail "qemu exit status $?: $(head -3 "$W/err.txt")"
tr '\0' '\n' < "$W/out.bin" | grep -a -E '^(ok|nack) ' > "$W/replies.txt" || true
grep -a -E '^node: ' "$W/err.txt" > "$W/summary.txt" || true  # semihosting writes to stderr
cat "$W/replies.txt" "$W/summary.txt" >&2
line() { sed -n "${1}p" "$W/replies.txt"; }
[ "$(wc -l < "$W/replies.txt")" -eq 6 ] || fail "want 6 replies"
[[ "$(line 1)" =~ ^ok\ 1\ info\ version=[0-9]+\.[0-9]+\.[0-9]+\ core=float\ imu=lsm6dsox\ imu_id=0x6c\ mag=lis3mdl\ mag_id=0x3d\ .*cal=none ]] || fail "info: $(line 1)"
[[ "$(line 2)" =~ ^ok\ 2\ cal\ gyro\ bias_dps=[-0-9.]+,[-0-9.]+,[-0-9.]+\  ]] || fail "cal gyro: $(line 2)"
[[ "$(line 3)" =~ ^ok\ 3\ cal\ store$ ]] || fail "cal store: $(line 3)"
[[ "$(line 4)" =~ ^ok\ 4\ reboot$ ]] || fail "reboot: $(line 4)"
[[ "$(line 5)" =~ ^ok\ 5\ info\ .*cal=stored\ .*cal_parts=1\  ]] || fail "info after the restart: $(line 5)"
[[ "$(line 6)" =~ ^ok\ 6\ counters\ .*nacks=0 ]] || fail "counters: $(line 6)"
grep -Eq ' reboots=1 rx_overflows=0 ' "$W/summary.txt" || fail "semihosting summary"
echo "PASS: info, cal gyro, cal store and a restart that loads it, through the an386 image's UART RX"
