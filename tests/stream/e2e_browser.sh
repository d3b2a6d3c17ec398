#!/usr/bin/env bash
# The live view in headless Chromium, fed by two live nodes (node-sim → TCP → marg-recv
# --http): the page shows the selected node's current quaternion and frame count (checked
# against marg-recv's own recording), both nodes in the selector, a screenshot, and the
# "stream stopped" state once the nodes are gone. With --body (the two nodes as upper arm and
# forearm, and a left arm that never sends, its elbow with a flexion window): the skeleton
# view's guided pose step (waiting, hold, flex, accepted; then "calibrate now" and a second
# pose accepted), its joint-angle readouts and plots (the rows marg-recv
# wrote to --body-out), and per segment its node's link and clock.
source "$(dirname "$0")/e2e_lib.sh"
need chromium
need python3
SHOT=${STREAM_SCREENSHOT:-$T/live_view.png}

# The pose window is in receiver seconds (CLOCK_MONOTONIC): 3.5-5.0 s from now (the filters settle first; 3.0 s left
# node 5 unsettled once, spread 2.8°, at a load of ~10); the nodes
# start at once below, and the recording's first seconds are still.
P0=$(python3 -c 'import time; print("%.3f" % (time.monotonic() + 3.5))')
# A left arm whose nodes never send, its elbow with a flexion window 0.5 s after the pose: the
# guided flow's functional step (state flex), then not applied for want of data.
F0=$(awk -v p="$P0" 'BEGIN { printf "%.3f", p + 1.5 }'); F1=$(awk -v p="$P0" 'BEGIN { printf "%.3f", p + 2.0 }')
cat >"$T/body.json" <<EOF
{"name": "arm", "segments": [{"name": "upper_arm_r", "node": 5, "side": "right"},
  {"name": "forearm_r", "node": 9, "side": "right"},
  {"name": "upper_arm_l", "node": 21, "side": "left"}, {"name": "forearm_l", "node": 22, "side": "left"}],
 "joints": [{"name": "elbow_r", "type": "elbow", "kind": "2dof", "parent": "upper_arm_r", "child": "forearm_r"},
  {"name": "elbow_l", "type": "elbow", "kind": "2dof", "parent": "upper_arm_l", "child": "forearm_l",
   "flexion_window": {"start_s": $F0, "end_s": $F1}}],
 "heading": {"segment": "upper_arm_r", "axis": "+x"}, "calibration": {"start_s": $P0, "still_s": 1.5}}
EOF
"$MARG_RECV" --listen 127.0.0.1:0 --http 127.0.0.1:0 --out-all "$T/all.csv" --quiet \
  --body "$T/body.json" --body-out "$T/joints.csv" 2>"$T/recv.err" &
RECV=$!; PIDS+=($RECV)
wait_for 10 grep -q "live view on" "$T/recv.err" || fail "marg-recv serves no live view"
ADDR=$(sed -n 's/.*listening on \([0-9.:]*\).*/\1/p' "$T/recv.err")
HTTP=$(sed -n 's|.*live view on http://\([0-9.:]*\)/.*|\1|p' "$T/recv.err")

node_json() { get /api/state | grep -o "{\"id\":$1,[^{]*" ; }
node_frames() { node_json "$1" | sed -n 's/.*"frames":\([0-9]*\).*/\1/p'; }
node_age_over() { node_json "$1" | awk -F'"age":' '{ split($2, a, ","); exit !(a[1] > '"$2"') }'; }
has_frames() { [ "$(node_frames "$1")" -ge "$2" ] 2>/dev/null; }

get / | grep -q 'MARG live view' || fail "index.html not served"
body_json() { get /api/state | grep -o '^{"event_clients":[0-9]*,"body":{"state":"[a-z]*","instruction":"[^"]*"'; }
b=$(body_json); echo "$b"
echo "$b" | grep -q '"state":"waiting","instruction":"get ready: in [0-9.]* s, hold the N-pose still for 1.5 s"' \
  || fail "the pose step does not say to get ready: $b"
get /three/build/three.module.js | head -c 2000 | grep -q 'REVISION' || fail "three.js not served (libjs-three)"

# Two nodes in real time with the raw block (--body needs it; the recording is 70 s; they are
# stopped once the page is checked).
"$NODE_SIM" --recording "$RECORDING" --tcp "$ADDR" --node-id 5 --speed 1 --raw 2>"$T/sim5.err" &
S5=$!; PIDS+=($S5)
"$NODE_SIM" --recording "$RECORDING" --chips icm20948 --tcp "$ADDR" --node-id 9 --speed 1 --raw 2>"$T/sim9.err" &
S9=$!; PIDS+=($S9)
# The pose window: the step says to hold still, then marg-recv accepts the pose.
holding() { body_json | grep -q '"state":"hold","instruction":"hold the N-pose still for 1.5 s: [0-9.]* s to go'; }
wait_for 10 holding || fail "the pose step does not say to hold still: $(body_json)"
# After the pose, the functional step: elbow_l's flexion window, its progress (nothing moves).
flexing() { body_json | grep -q '"state":"flex","instruction":"flex elbow_l three times, swinging upper_arm_l too: [0-9.]* s to go (0 flexions, 0 deg seen)"'; }
wait_for 10 flexing || fail "the step does not say to flex the elbow: $(body_json)"
wait_for 20 has_frames 5 300 || fail "node 5 is not streaming"
wait_for 20 has_frames 9 300 || fail "node 9 is not streaming"
wait_for 10 grep -q "body: calibrated" "$T/recv.err" || fail "the pose was not accepted: $(grep body: "$T/recv.err")"
heading=$(sed -n 's/.*body: calibrated, heading in the pose \([-0-9.]*\) deg.*/\1/p' "$T/recv.err")
rows_over() { [ "$(wc -l <"$T/joints.csv")" -gt "$1" ]; }
wait_for 5 rows_over 20 || fail "no joint rows in --body-out"

# Live: the page presses "calibrate now" (a pose window 0.2 s on; the recording is still for
# its first 33 s) once it sees the pose accepted, and closes its event stream once marg-recv
# has decided that window; 500 ms (virtual) later the DOM is read and the screenshot taken
# (one Chromium start for both: each costs seconds).
chrome --virtual-time-budget=500 --window-size=1280,900 --screenshot="$SHOT" --dump-dom \
  "http://$HTTP/?node=5&bodycal=auto&bodyin=0.2" >"$T/live.html" || fail "chromium failed"
[ "$(stat -c %s "$SHOT")" -gt 20000 ] || fail "screenshot $SHOT looks empty"
echo "screenshot: $SHOT"
grep -q 'data-closed="true"' "$T/live.html" || fail "the page got no samples"
readout=$(grep -o '<section id="readout"[^>]*>' "$T/live.html")
echo "$readout"
grep -q 'id="status" data-state="live"' "$T/live.html" || fail "status is not live"
attr() { echo "$readout" | sed -n "s/.* data-$1=\"\\([^\"]*\\)\".*/\\1/p"; }
expect_eq "$(attr node)" 5 "selected node"
seq=$(attr seq); frames=$(attr frames)
[ "$frames" -ge 300 ] || fail "frame count $frames"
expect_eq "$frames" $(( seq + 1 )) "frames = seq + 1 on a clean link"
grep -q '<option value="9">node 9</option>' "$T/live.html" || fail "node 9 missing from the selector"
# The skeleton view: the second pose ("calibrate now") accepted with marg-recv's heading, the
# step having gone through waiting and hold; both segments drawn, the elbow's readouts the
# values of the --body-out row the page shows (after the second window: the rows go on), per
# segment its node live on its link with a fitted clock and the mounting angle marg-recv
# printed for that pose.
bpanel=$(grep -o '<section id="body-panel"[^>]*>' "$T/live.html"); echo "$bpanel"
echo "$bpanel" | grep -q 'data-state="accepted"' || fail "the skeleton view does not show the pose accepted"
echo "$bpanel" | grep -q 'data-poses="2,0"' || fail "the page did not see a second pose accepted"
echo "$bpanel" | grep -Eq 'data-steps="waiting,hold,(checking,)?accepted"' || fail "calibrate now: the steps shown"
# The functional step (run once, with the first pose): elbow_l's window shown, nothing
# counted, not applied (no data).
grep -q '<tr data-joint="elbow_l" data-flexions="0" data-seen="0" data-applied="false"><td>elbow_l</td><td>[0-9.]* … [0-9.]*</td><td>0</td><td>0</td><td>not applied</td></tr>' \
  "$T/live.html" || fail "the functional step's row: $(grep -o '<table id="body-functional".\{0,400\}' "$T/live.html")"
expect_eq "$(grep -c 'body: calibrated, heading' "$T/recv.err")" 2 "poses accepted (marg-recv)"
win_end=$(sed -n 's/.*body: pose window requested: [0-9.]* … \([0-9.]*\) s$/\1/p' "$T/recv.err")
[ -n "$win_end" ] || fail "marg-recv did not print the requested window"
heading=$(sed -n 's/.*body: calibrated, heading in the pose \([-0-9.]*\) deg.*/\1/p' "$T/recv.err" | tail -1)
echo "$bpanel" | grep -q 'data-drawn="2"' || fail "the skeleton view did not draw both segments"
grep -q "<p id=\"body-step\" class=\"step\" data-state=\"accepted\">pose accepted: the subject faces $heading deg from north towards west; elbow_l: no functional step (a segment has no data)</p>" \
  "$T/live.html" || fail "the pose step does not show marg-recv's acceptance: $(grep -o '<p id="body-step"[^<]*' "$T/live.html")"
bt=$(echo "$bpanel" | sed -n 's/.* data-t="\([0-9.]*\)".*/\1/p')
[ -n "$bt" ] || fail "the skeleton view shows no row"
awk -v t="$bt" -v e="$win_end" 'BEGIN { exit !(t > e) }' || fail "the row shown ($bt s) is not after the second window ($win_end s)"
wait_for 5 grep -q "^$bt," "$T/joints.csv" || fail "the row at $bt s is not in --body-out"
jrow=$(grep "^$bt," "$T/joints.csv"); echo "body-out: $jrow"
expect_eq "$(head -1 "$T/joints.csv")" "t,elbow_r_flexion,elbow_r_pronation,elbow_l_flexion,elbow_l_pronation" "joint columns"
for c in 2 3; do
  col=$(head -1 "$T/joints.csv" | cut -d, -f$c)
  shown=$(grep -o "<tr data-col=\"$col\" data-value=\"[^\"]*\"><td>$col</td><td>[^<]*</td>" "$T/live.html")
  [ -n "$shown" ] || fail "no readout for $col"
  echo "$shown"
  awk -v s="$shown" -v f="$(echo "$jrow" | cut -d, -f$c)" 'BEGIN {
    split(s, a, "\""); v = a[4]; sub(/<\/td>$/, "", s); sub(/.*<td>/, "", s)
    d = v - f; if (d < 0) d = -d; e = s - f; if (e < 0) e = -e
    if (f == "nan" || d > 1e-9 || e > 0.051) { print "shown " v " (" s "), written " f; exit 1 } }' \
    || fail "readout $col is not the --body-out value"
done
# The joint-angle plots: per column the rows of the last 10 s (marg-recv's history, one per
# 0.1 s, then the rows sent), the last point the readout's row, the first one a --body-out row.
for c in 2 3; do
  col=$(head -1 "$T/joints.csv" | cut -d, -f$c)
  cv=$(grep -o "<canvas [^>]*data-col=\"$col\"[^>]*>" "$T/live.html"); echo "$cv"
  pa() { echo "$cv" | sed -n "s/.* data-$1=\"\([^\"]*\)\".*/\1/p"; }
  value=$(grep -o "<tr data-col=\"$col\" data-value=\"[^\"]*\"" "$T/live.html" | sed 's/.*data-value="\([^"]*\)"/\1/')
  expect_eq "$(pa t-last)" "$bt" "$col plot: the last point's time is the readout's row"
  awk -v a="$(pa last)" -v b="$value" 'BEGIN { exit !(a == b + 0 && a != "") }' || fail "$col plot ends at $(pa last), the readout is $value"
  first=$(grep "^$(pa t-first)," "$T/joints.csv" | cut -d, -f$c)
  awk -v a="$(pa first)" -v b="$first" -v n="$(pa points)" -v t0="$(pa t-first)" -v t1="$(pa t-last)" 'BEGIN {
    exit !(b != "" && a == b + 0 && n >= 30 && t1 - t0 <= 10 && t1 - t0 >= 2.9) }' \
    || fail "$col plot: first point $(pa t-first) $(pa first) (--body-out: $first), $(pa points) points"
done
for n in 5 9; do
  link=$(node_json $n | sed -n 's/.*"link":"\([^"]*\)".*/\1/p')
  mount=$(sed -n "s/.*body: node $n [a-z_]*: pose .*, mount \([0-9.]*\) deg$/\1/p" "$T/recv.err" | tail -1)
  [ -n "$mount" ] || fail "no mounting angle printed for node $n"
  grep -q "<tr data-node=\"$n\" data-link=\"$link\" data-live=\"live\" data-clock=\"fitted\"><td>[a-z_]*</td><td>$n</td><td>$link: live</td><td>clock [-+][0-9.]* ppm, resid [0-9.]* ms</td><td>[0-9]*</td><td>$mount</td>" \
    "$T/live.html" || fail "segment of node $n: link/alignment not shown: $(grep -o "<tr data-node=\"$n\" data-link.*</tr>" "$T/live.html" | head -c 400)"
done
# The quaternion shown is the one marg-recv received for that frame.
wait_for 5 grep -q "^5,$seq," "$T/all.csv" || fail "frame $seq of node 5 not in marg-recv's recording"
row=$(grep "^5,$seq," "$T/all.csv")
awk -v row="$row" -v w="$(attr qw)" -v x="$(attr qx)" -v y="$(attr qy)" -v z="$(attr qz)" 'BEGIN {
  split(row, f, ","); d = 0
  for (i = 0; i < 4; ++i) { v = (i == 0 ? w : i == 1 ? x : i == 2 ? y : z) - f[5 + i]; if (v < 0) v = -v; if (v > d) d = v }
  n = w * w + x * x + y * y + z * z
  if (d > 1e-6 || n < 0.999 || n > 1.001) { print "q differs by " d ", norm " n; exit 1 } }' \
  || fail "page quaternion vs recorded frame"

# "calibrate now" refused with a reason (409): not a number; a window already running.
post() {  # post PATH: the whole answer to a POST on the live view's server
  exec 3<>"/dev/tcp/${HTTP%:*}/${HTTP#*:}"
  printf 'POST %s HTTP/1.0\r\nHost: x\r\nContent-Length: 0\r\n\r\n' "$1" >&3
  cat <&3
  exec 3<&-
}
a=$(post "/api/body/calibrate?in=x")
echo "$a" | grep -q '^HTTP/1.1 409' && echo "$a" | grep -q '{"error":"in=x: not a number of seconds"}' \
  || fail "calibrate now with in=x: $a"
post "/api/body/calibrate?in=0" | grep -q '"state":"hold"' || fail "calibrate now with in=0 does not hold at once"
a=$(post "/api/body/calibrate?in=1")
echo "$a" | grep -q '^HTTP/1.1 409' && echo "$a" | grep -q 'has started and is not decided yet' \
  || fail "calibrate now while a window runs: $a"

# The stream stops: within the page (no sample for a second of its time) ...
chrome --virtual-time-budget=2500 --dump-dom "http://$HTTP/?node=5&frames=20" >"$T/pause.html"
grep -q 'id="status" data-state="stopped"' "$T/pause.html" || fail "no stopped state after a second without samples"
# ... and for real: the nodes go away, a page opened now shows the last state as stopped.
kill "$S5" "$S9"
wait_for 10 node_age_over 5 1.2 || fail "node 5 still sending"
chrome --virtual-time-budget=500 --dump-dom "http://$HTTP/?node=5&stats=1" >"$T/stopped.html"
grep -q 'id="status" data-state="stopped"' "$T/stopped.html" || fail "stopped stream not shown as stopped"
grep -q '<div id="stopped-banner">' "$T/stopped.html" || fail "stopped banner hidden"
grep -q 'data-node="5"' "$T/stopped.html" || fail "last state of node 5 not shown"
grep -q '<tr data-node="5" data-link="[^"]*" data-live="stopped"' "$T/stopped.html" \
  || fail "the skeleton view does not show node 5 stopped: $(grep -o '<tr data-node="5" data-link[^>]*>' "$T/stopped.html")"

kill -TERM "$RECV"
rc=0; wait_pid 10 "$RECV" || rc=$?
expect_eq "$rc" 0 "marg-recv exit status after SIGTERM"
grep -q "stopped (signal)" "$T/recv.err" || fail "marg-recv did not stop on SIGTERM"
grep -q "body: calibrated=1 refused=0 rows=.* poses_accepted=3 poses_refused=0$" "$T/recv.err" || fail "body summary: $(grep 'body: calibrated=' "$T/recv.err")"
echo "PASS: live view shows node 5 (seq $seq, $frames frames), both nodes, live then stopped; skeleton view: pose accepted, elbow readouts = --body-out row $bt"
