#!/usr/bin/env bash
# Commands through a QEMU image's UART RX (mps2-an386: the CMSDK UART0 RX interrupt into the
# node's ring, read one byte at a time by the node), and a real restart that loads what was
# stored: two QEMU runs on one storage file (the image's --storage: hal::Storage in a host file
# through semihosting; the emulated machine has no persistent flash).
#   run 1, fresh storage: `info` (cal=none), `cal gyro 1`, `cal store`, `reboot` (the node built
#          anew in place on the same storage) and `info` (cal=stored), `counters`;
#   run 2, the file run 1 wrote: `info` must report the stored calibration, `counters`;
#   run 3, the micro:bit image (nRF51 UART RX): `info`, `cal mag start`, `cal mag status`,
#          `counters`.
# `qemu_commands.sh mag` instead runs the magnetometer calibration on the micro:bit image (the
# M0, 16 KiB of RAM): a full-sphere tumble on a magnetometer with the hard and soft iron of
# e2e_calibration.sh (applied to the recording's field before the chip model quantises it),
# `cal mag start`, `cal mag status`, `cal mag stop`: the reply must be ok with the hard iron
# within 0.5 uT of (25, -40, 15) and the soft iron within 1 %. (The refusal of a half tumble,
# naming what is missing, is e2e_calibration.sh's on node-sim: the same code.)
# The commands are text lines on QEMU's serial input (-serial stdio, stdin from a file), ended
# by an EOT byte; the image's --await-downlink holds the replay until the EOT has arrived (QEMU
# delivers serial input at its own pace, not the guest's), so every command waits in the ring
# and the replies come at the same samples on every run. The replies are text lines between
# the binary frames of the stream.
set -euo pipefail
: "${MARG_ARM_BUILD_DIR:?}" "${MARG_QEMU_WORK:?}"
W=$MARG_QEMU_WORK/commands
mkdir -p "$W"
fail() { echo "FAIL: $*" >&2; exit 1; }
# rec_3s.bin: 3 s of BROAD's still start (qemu.prepare_recordings).
# QEMU 7.2 sometimes delivers no serial input at all to a run (its main loop is not woken to
# poll stdin; docs/session-notes/s4-calib-qemu.md has the counts). The image counts that (downlink_timeouts=1, after 0.25 s of
# guest time) and the run is started again, at most 8 times, each retry printed; a run that
# got its input is never retried. (Session 6's clean-clone CI on an idle machine needed more
# than 3 attempts once.)
retries=0
run() {  # run N [MACHINE IMAGE STORAGE]
  local k
  for k in 1 2 3 4 5 6 7 8; do
    [ "$1" = 1 ] && rm -f "$W/storage.bin"  # run 1 starts from fresh storage
    attempt "$@"
    grep -Eq ' downlink_timeouts=1 ' "$W/summary$1.txt" || return 0
    retries=$((retries + 1))
    echo "run $1: QEMU delivered no input (attempt $k), starting it again" >&2
  done
  fail "run $1: no input in 8 attempts"
}
attempt() {  # attempt N [MACHINE IMAGE STORAGE REC EXTRA]: stdin $W/in$N.txt → $W/out$N.bin, $W/replies$N.txt, $W/summary$N.txt
  # A workaround of a QEMU 7.2 quirk, not part of what is tested: on an idle host QEMU read no
  # serial input, with one core kept busy it did (the counts are in commit 7961f04's message).
  # So a bounded busy loop runs beside each attempt and is stopped after it.
  timeout 60 sh -c 'while :; do :; done' &
  local busy=$!
  timeout 120 qemu-system-arm -M "${2:-mps2-an386}" -display none -monitor none -serial stdio -icount shift=0 \
    -semihosting-config "enable=on,target=native,arg=marg,arg=node,arg=${5:-$MARG_QEMU_WORK/rec_3s.bin},arg=--storage,arg=$W/${4:-storage.bin},arg=--await-downlink${6:-}" \
    -kernel "$MARG_ARM_BUILD_DIR/${3:-marg-an386}.elf" < "$W/in$1.txt" > "$W/out$1.bin" 2> "$W/err$1.txt" \
    || { rc=$?; kill "$busy" 2>/dev/null; fail "run $1: qemu exit status $rc: $(head -3 "$W/err$1.txt")"; }
  kill "$busy" 2>/dev/null; wait "$busy" 2>/dev/null || true
  tr '\0' '\n' < "$W/out$1.bin" | grep -a -E '^(ok|nack) ' > "$W/replies$1.txt" || true
  grep -a -E '^node(-fit)?: ' "$W/err$1.txt" > "$W/summary$1.txt" || true  # semihosting writes to stderr
  echo "--- run $1" >&2
  cat "$W/replies$1.txt" "$W/summary$1.txt" >&2
  grep -Eq ' downlink_timeouts=1 ' "$W/summary$1.txt" && return 0
  grep -Eq ' rx_overflows=0 .*downlink_timeouts=0 ' "$W/summary$1.txt" || fail "run $1: semihosting summary"
}
line() { sed -n "${2}p" "$W/replies$1.txt"; }

if [ "${1:-commands}" = mag ]; then
  : "${MARG_SCENARIO:?}" "${MARG_QEMU_REF:?}"
  # The tumble (a marg-scenario spec, 208 Hz) turns about x 8 times, stepping the x axis 30
  # degrees about y, then 7 times about z stepping about x (the calibration scenario's tumble
  # at three times its pace, with 2 turns more of each: its 6 + 5 gave 71-74 % of the
  # directions in the calibrated frame, under the 75 % asked). It ends with a 4 s hold while the
  # fit runs in slices after `cal mag stop` (on the M0 that takes about 2.6 s of node time).
  tumble() {  # tumble FILE TURNS_ABOUT_X TURNS_ABOUT_Z
    {
      printf 'description tumble for cal mag on the micro:bit\nstart 0 0 0\nhold 1\n'
      for i in $(seq "$2"); do printf 'turn 1 x 360\nturn 0.5 y 30\n'; done
      for i in $(seq "$3"); do printf 'turn 1 z 360\nturn 0.5 x 30\n'; done
      printf 'hold 4\n'
    } > "$1"
  }
  # u = A m + b: the soft and hard iron of e2e_calibration.sh's --chip-error, on the field.
  distort() {  # distort IN.csv.gz OUT.csv
    python3 - "$1" "$2" <<'PY'
import gzip, sys
A = [[1.08, 0.05, -0.04], [0.05, 0.92, 0.03], [-0.04, 0.03, 1.05]]
b = [25.0, -40.0, 15.0]
with gzip.open(sys.argv[1], "rt") as f, open(sys.argv[2], "w") as o:
    cols = None
    for line in f:
        if line.startswith("#"):
            o.write(line)
            continue
        if cols is None:
            cols = line.rstrip("\n").split(",")
            mi = [cols.index("mag_%s[uT]" % a) for a in "xyz"]
            o.write(line)
            continue
        v = line.rstrip("\n").split(",")
        m = [float(v[i]) for i in mi]
        for r in range(3):
            v[mi[r]] = "%.6f" % (sum(A[r][c] * m[c] for c in range(3)) + b[r])
        o.write(",".join(v) + "\n")
PY
  }
  tumble "$W/full.spec" 8 7
  "$MARG_SCENARIO" --spec "$W/full.spec" --seed 1 --errors off --out "$W/full.csv.gz" 2>>"$W/scenario.err"
  distort "$W/full.csv.gz" "$W/full.csv"
  "$MARG_QEMU_REF" prepare "$W/full.csv" "$W/full.bin" 2>>"$W/scenario.err"
  # 1 s hold + 15 turns of 1.5 s = 23.5 s; the stop 0.5 s after the motion ends
  printf '1 cal mag start\n\0042 cal mag status\n3 cal mag stop\n\004' > "$W/in4.txt"
  run 4 microbit marg-microbit storage.mb.bin "$W/full.bin" ",arg=--release-at,arg=24"
  [ "$(wc -l < "$W/replies4.txt")" -eq 3 ] || fail "run 4: want 3 replies"
  [[ "$(line 4 1)" =~ ^ok\ 1\ cal\ mag\ start ]] || fail "microbit cal mag start: $(line 4 1)"
  [[ "$(line 4 2)" =~ ^ok\ 2\ cal\ mag\ status\ .*missing=none\ .*ready=1\ fitting=0 ]] || fail "microbit cal mag status: $(line 4 2)"
  python3 - "$(line 4 3)" <<'PY' || fail "microbit cal mag stop: $(line 4 3)"
import re, sys
r = sys.argv[1]
m = re.match(r"ok 3 cal mag stop hard_uT=(\S+) soft=(\S+) ", r)
assert m, r
h = [float(x) for x in m.group(1).split(",")]
S = [float(x) for x in m.group(2).split(",")]
assert all(abs(a - b) <= 0.5 for a, b in zip(h, [25.0, -40.0, 15.0])), h
# S undoes A up to the field's scale (det S = 1): S A is a multiple of the identity, within 1 %
A = [[1.08, 0.05, -0.04], [0.05, 0.92, 0.03], [-0.04, 0.03, 1.05]]
SA = [[sum(S[3 * i + k] * A[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
g = (SA[0][0] + SA[1][1] + SA[2][2]) / 3
assert all(abs(SA[i][j] / g - (i == j)) <= 0.01 for i in range(3) for j in range(3)), SA
PY
  grep -Eq '^node: .* lines=[0-9]+ ' "$W/summary4.txt" || fail "run 4: summary"
  echo "PASS ($retries retries): cal mag on the micro:bit image: a tumble's hard and soft iron recovered"
  exit 0
fi

printf '1 info\n2 cal gyro 1\n3 cal store\n4 reboot\n5 info\n6 counters\n\004' > "$W/in1.txt"
run 1
[ "$(wc -l < "$W/replies1.txt")" -eq 6 ] || fail "run 1: want 6 replies"
[[ "$(line 1 1)" =~ ^ok\ 1\ info\ version=[0-9]+\.[0-9]+\.[0-9]+\ core=float\ imu=lsm6dsox\ imu_id=0x6c\ mag=lis3mdl\ mag_id=0x3d\ .*cal=none ]] || fail "info: $(line 1 1)"
[[ "$(line 1 2)" =~ ^ok\ 2\ cal\ gyro\ bias_dps=[-0-9.]+,[-0-9.]+,[-0-9.]+\  ]] || fail "cal gyro: $(line 1 2)"
[[ "$(line 1 3)" =~ ^ok\ 3\ cal\ store$ ]] || fail "cal store: $(line 1 3)"
[[ "$(line 1 4)" =~ ^ok\ 4\ reboot$ ]] || fail "reboot: $(line 1 4)"
[[ "$(line 1 5)" =~ ^ok\ 5\ info\ .*cal=stored\ .*cal_parts=1\  ]] || fail "info after the in-place reboot: $(line 1 5)"
[[ "$(line 1 6)" =~ ^ok\ 6\ counters\ .*nacks=0 ]] || fail "counters: $(line 1 6)"
grep -Eq ' reboots=1 ' "$W/summary1.txt" || fail "run 1: reboots"
# The A/B record's magic ("MRGS", calib/ab_store.hpp) at the start of slot A of the file run 1
# wrote (a first store goes to slot A).
[ "$(od -A n -t x1 -N 4 "$W/storage.bin" | tr -d ' ')" = 4d524753 ] || fail "no calibration record in slot A of the storage file"
cp "$W/storage.bin" "$W/storage.run1.bin"

printf '1 info\n2 counters\n\004' > "$W/in2.txt"
run 2
[ "$(wc -l < "$W/replies2.txt")" -eq 2 ] || fail "run 2: want 2 replies"
[[ "$(line 2 1)" =~ ^ok\ 1\ info\ .*cal=stored\ .*cal_parts=1\  ]] || fail "info after the restart: $(line 2 1)"
[[ "$(line 2 2)" =~ ^ok\ 2\ counters\ .*nacks=0 ]] || fail "run 2 counters: $(line 2 2)"
cmp -s "$W/storage.bin" "$W/storage.run1.bin" || fail "run 2 changed the storage file"
grep -Eq ' reboots=0 ' "$W/summary2.txt" || fail "run 2: reboots"
# The micro:bit image (nRF51 UART RX): `cal mag` runs there too (the tumble and its fit are
# `qemu_commands.sh mag`); on BROAD's still start it has few points.
rm -f "$W/storage.mb.bin"
printf '1 info\n2 cal mag start\n3 cal mag status\n4 counters\n\004' > "$W/in3.txt"
run 3 microbit marg-microbit storage.mb.bin
[ "$(wc -l < "$W/replies3.txt")" -eq 4 ] || fail "run 3: want 4 replies"
[[ "$(line 3 1)" =~ ^ok\ 1\ info\ .*core=fixed\ .*cal=none ]] || fail "microbit info: $(line 3 1)"
[[ "$(line 3 2)" =~ ^ok\ 2\ cal\ mag\ start ]] || fail "microbit cal mag start: $(line 3 2)"
[[ "$(line 3 3)" =~ ^ok\ 3\ cal\ mag\ status\ points=[0-9]+\ .*ready=0\ fitting=0 ]] || fail "microbit cal mag status: $(line 3 3)"
[[ "$(line 3 4)" =~ ^ok\ 4\ counters\ .*nacks=0 ]] || fail "microbit counters: $(line 3 4)"
echo "PASS ($retries retries): info, cal gyro, cal store, then a second QEMU run on the same storage file loads it, through the an386 image's UART RX; the micro:bit's answers cal mag"
