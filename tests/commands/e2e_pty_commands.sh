#!/usr/bin/env bash
# Every command end to end: node-sim (paced, its stream on one end of a socat pty pair and
# its downlink read back from it) ↔ marg-ctl on the other end, as frames and as text lines;
# then over TCP (marg-ctl --listen, node-sim --tcp); then a process restart that loads what
# `cal store` wrote (node-sim --storage). Replies are checked field by field.
source "$(dirname "$0")/../stream/e2e_lib.sh"

# run_session NAME [marg-ctl link options...] < commands: replies (one per line) in $T/NAME.out
expect_reply() {  # FILE LINE_NO PATTERN
  local got
  got=$(sed -n "${2}p" "$1")
  [[ "$got" =~ $3 ]] || fail "$1 line $2: got '$got', want /$3/"
}

COMMANDS='info
stream off
stream on
decimate 3
decimate 1
raw on
raw off
bias on
bias off
id 5
id 1
tare
tare 1 0 0 0
tare reset
time set 5000000
time get
cal store
cal load
cal erase
cal load
cal gyro
cal mag status
cal mag start
cal mag status
cal gyro
cal mag stop
cal acc start
cal acc status
cal acc stop
decimate 0
launch
counters
reboot
info'
check_session() {  # FILE: the replies to $COMMANDS, in order
  local f=$1
  expect_eq "$(wc -l < "$f")" 34 "replies in $f"
  expect_reply "$f" 1 '^ok [0-9]+ info version=[0-9.]+ core=float imu=lsm6dsox imu_id=0x6c mag=lis3mdl mag_id=0x3d .*settings=0x[0-9a-f]{8} cal=none'
  expect_reply "$f" 2 '^ok [0-9]+ stream off$'
  expect_reply "$f" 3 '^ok [0-9]+ stream on$'
  expect_reply "$f" 4 '^ok [0-9]+ decimate n=3$'
  expect_reply "$f" 5 '^ok [0-9]+ decimate n=1$'
  expect_reply "$f" 6 '^ok [0-9]+ raw on$'
  expect_reply "$f" 7 '^ok [0-9]+ raw off$'
  expect_reply "$f" 8 '^ok [0-9]+ bias on$'
  expect_reply "$f" 9 '^ok [0-9]+ bias off$'
  expect_reply "$f" 10 '^ok [0-9]+ id node=5$'
  expect_reply "$f" 11 '^ok [0-9]+ id node=1$'
  expect_reply "$f" 12 '^ok [0-9]+ tare q=[-0-9.]+,0.0+,0.0+,[-0-9.]+$'
  expect_reply "$f" 13 '^ok [0-9]+ tare q='
  expect_reply "$f" 14 '^ok [0-9]+ tare reset$'
  expect_reply "$f" 15 '^ok [0-9]+ time set t_us=5000000$'
  expect_reply "$f" 16 '^ok [0-9]+ time get t_us=50[0-9]{5} seq=[0-9]+$'
  expect_reply "$f" 17 '^ok [0-9]+ cal store$'
  expect_reply "$f" 18 '^ok [0-9]+ cal load$'
  expect_reply "$f" 19 '^ok [0-9]+ cal erase$'
  expect_reply "$f" 20 '^nack [0-9]+ unavailable not-found$'
  expect_reply "$f" 21 "$GYRO_REPLY"
  expect_reply "$f" 22 "$MAG_STATUS_REPLY"
  # A calibration session through the link: the replay is not a tumble and holds no faces, so
  # both fits are refused with what is missing; meanwhile another calibration is busy.
  expect_reply "$f" 23 '^ok [0-9]+ cal mag start$'
  expect_reply "$f" 24 '^ok [0-9]+ cal mag status points=[0-9]+ coverage_pct=[0-9]+ missing=[-+xyz,]+ samples=[0-9]+ ready=0 fitting=0$'
  expect_reply "$f" 25 '^nack [0-9]+ busy calibration running$'
  expect_reply "$f" 26 '^nack [0-9]+ failed (too-few-points|under-covered).* missing [-+xyz, ]+$'
  expect_reply "$f" 27 '^ok [0-9]+ cal acc start$'
  expect_reply "$f" 28 '^ok [0-9]+ cal acc status poses=[0-9]+ faces=[-+xyz,a-z]+ missing=[-+xyz,]+ last=[a-z]+ ready=0 fitting=0$'
  expect_reply "$f" 29 '^nack [0-9]+ failed too-few-poses; no pose with [-+xyz, ]+ up$'
  expect_reply "$f" 30 '^nack [0-9]+ out-of-range$'
  expect_reply "$f" 31 '^nack [0-9]+ unknown-command$'
  expect_reply "$f" 32 '^ok [0-9]+ counters lines=[0-9]+ .* nacks=[0-9]+ by_reason=1,0,0,0,0,1,1,[0-9],[2-9]'
  expect_reply "$f" 33 '^ok [0-9]+ reboot$'
  expect_reply "$f" 34 '^ok [0-9]+ info version=.* cal=none'
}
# The gyro window falls in BROAD's still start (or, on a slow machine, later: then refused).
GYRO_REPLY='^(ok [0-9]+ cal gyro bias_dps=[-0-9.]+,[-0-9.]+,[-0-9.]+ |nack [0-9]+ failed )'
MAG_STATUS_REPLY='^nack [0-9]+ unavailable no cal mag session$'


start_socat
for form in binary text; do
  ctl_opt=(); [ "$form" = text ] && ctl_opt=(--text)
  # Paced at the recording's speed (70 s): ample for the session; stopped when it is done.
  "$NODE_SIM" --recording "$RECORDING" --format "$form" --serial "$T/b" --speed 1 --out "$T/sim_$form.csv" \
    2>"$T/sim_$form.err" &
  SIM=$!; PIDS+=($SIM)
  echo "$COMMANDS" | "$MARG_CTL" --serial "$T/a" "${ctl_opt[@]}" --timeout 10 - >"$T/$form.out" 2>"$T/ctl_$form.err" \
    || [ $? -eq 1 ] || fail "marg-ctl ($form) link failure: $(cat "$T/ctl_$form.err")"
  kill "$SIM" 2>/dev/null || true; wait "$SIM" 2>/dev/null || true
  check_session "$T/$form.out"
  echo "ok: every command through the pty as $form"
done

# JSON for scripts: one object per reply.
"$NODE_SIM" --recording "$RECORDING" --serial "$T/b" --speed 1 --out "$T/sim_json.csv" 2>"$T/sim_json.err" &
SIM=$!; PIDS+=($SIM)
"$MARG_CTL" --serial "$T/a" --json --timeout 10 info >"$T/json.out" 2>"$T/ctl_json.err" || fail "marg-ctl --json info"
kill "$SIM" 2>/dev/null || true; wait "$SIM" 2>/dev/null || true
grep -Eq '^\{"ok":true,"req_id":[0-9]+,"node":1,"reason":"ok","command":"info","fields":\{"version":"[0-9.]+","core":"float","imu":"lsm6dsox","imu_id":"0x6c",.*"decimate":1,.*\},"text":"info ' "$T/json.out" \
  || fail "JSON reply: $(cat "$T/json.out")"
echo "ok: --json"

# TCP: marg-ctl listens, node-sim connects and reads its commands from the same socket.
PORT=$(( 20000 + RANDOM % 20000 ))
( printf 'info\ncounters\n' | "$MARG_CTL" --listen "127.0.0.1:$PORT" --max-time 20 --timeout 10 - >"$T/tcp.out" 2>"$T/ctl_tcp.err" ) &
CTL=$!; PIDS+=($CTL)
wait_for 10 grep -q "listening on" "$T/ctl_tcp.err" || fail "marg-ctl did not listen"
"$NODE_SIM" --recording "$RECORDING" --tcp "127.0.0.1:$PORT" --speed 1 --out "$T/sim_tcp.csv" 2>"$T/sim_tcp.err" &
SIM=$!; PIDS+=($SIM)
rc=0; wait_pid 30 "$CTL" || rc=$?
kill "$SIM" 2>/dev/null || true; wait "$SIM" 2>/dev/null || true
expect_eq "$rc" 0 "marg-ctl over TCP"
expect_reply "$T/tcp.out" 1 '^ok [0-9]+ info version='
expect_reply "$T/tcp.out" 2 '^ok [0-9]+ counters lines='
echo "ok: over TCP"

# A process restart: the first run stores, the second loads it at start-up.
printf '1 cal store\n' > "$T/store.cmds"
printf '0.5 info\n' > "$T/info.cmds"
"$NODE_SIM" --recording "$RECORDING" --out "$T/r1.csv" --storage "$T/node.store" --commands "$T/store.cmds" \
  --replies "$T/r1.replies" 2>"$T/r1.err" || fail "node-sim run 1"
grep -Eq '^1\.[0-9]+ ok 1 cal store$' "$T/r1.replies" || fail "run 1: $(cat "$T/r1.replies")"
"$NODE_SIM" --recording "$RECORDING" --out "$T/r2.csv" --storage "$T/node.store" --commands "$T/info.cmds" \
  --replies "$T/r2.replies" 2>"$T/r2.err" || fail "node-sim run 2"
grep -q "calibration ok" "$T/r2.err" || fail "run 2 did not load the stored calibration: $(head -3 "$T/r2.err")"
grep -Eq ' ok 1 info .* cal=stored' "$T/r2.replies" || fail "run 2: $(cat "$T/r2.replies")"
echo "ok: cal store survives a restart"
echo "PASS: commands end to end (pty binary + text, JSON, TCP, restart)"
