#!/usr/bin/env bash
# The live view's calibration panel in headless Chromium against a live node: node-sim runs
# marg-scenario's `calibration` motion (still 4 s, six faces, a full-sphere tumble; here with
# 40 s more of stillness at the start and 20 s at the end) on a magnetometer with hard and soft iron, over TCP into
# marg-recv --http, at 30× real time. The page, run by its ?cal=auto hook through the panel's
# own start/stop code, starts a session on its first sample (marg-recv sends `raw on` and
# `cal mag start` to the node and feeds the raw block to the firmware's calib::MagCalibrator)
# and stops it at once: the node refuses the fit and names what is missing. It starts a second
# session at once (before the tumble, which starts at 77 s: 2.5 s of wall time for the page's
# three round trips) and stops it at 126 s of the node's time, after the tumble: the node's
# fit. (The session starts and stops in stillness, so the browser's timing does not change
# what the node collects; docs/session-notes/s4-panel-ble.md has the start times tried.) Checks: the coverage shown rises, missing directions are shown, the
# fit and the refusal are shown as the node sent them, the fitted hard iron is the chip's, and
# the host's calibrator (the same code on the raw block) agrees with the node's.
source "$(dirname "$0")/e2e_lib.sh"
need chromium
: "${MARG_SCENARIO:?}"
SHOT=${STREAM_SCREENSHOT_CAL:-$T/cal_panel.png}
HARD=(25 -40 15)

{ "$MARG_SCENARIO" --show calibration | sed '/^start /a hold 40'; echo "hold 20"; } >"$T/calibration.spec"
"$MARG_SCENARIO" --spec "$T/calibration.spec" --seed 3 --errors off --out "$T/calibration.csv.gz" 2>"$T/scenario.err"

# With --body, a pose that cannot be accepted: node 7 turns (or has no raw block yet) in the
# window and the heading segment's node 8 never sends; the skeleton view shows the refusal.
need python3
P0=$(python3 -c 'import time; print("%.3f" % (time.monotonic() + 1.0))')
cat >"$T/body.json" <<EOF
{"name": "arm", "segments": [{"name": "upper_arm_r", "node": 7}, {"name": "forearm_r", "node": 8}],
 "joints": [{"name": "elbow_r", "type": "elbow", "kind": "2dof", "parent": "upper_arm_r", "child": "forearm_r"}],
 "heading": {"segment": "forearm_r", "axis": "+x"}, "calibration": {"start_s": $P0, "still_s": 0.5}}
EOF
"$MARG_RECV" --listen 127.0.0.1:0 --http 127.0.0.1:0 --quiet --body "$T/body.json" --body-out "$T/joints.csv" \
  2>"$T/recv.err" &
RECV=$!; PIDS+=($RECV)
wait_for 10 grep -q "live view on" "$T/recv.err" || fail "marg-recv serves no live view"
ADDR=$(sed -n 's/.*listening on \([0-9.:]*\).*/\1/p' "$T/recv.err")
HTTP=$(sed -n 's|.*live view on http://\([0-9.:]*\)/.*|\1|p' "$T/recv.err")
clients() { [ "$(get /api/state | sed -n 's/^{"event_clients":\([0-9]*\).*/\1/p')" -ge 1 ]; }

# The page first (it starts the session on the node's first sample), then the node.
CHROME_TIMEOUT=40 chrome --virtual-time-budget=500 --window-size=1280,1500 --screenshot="$SHOT" --dump-dom \
  "http://$HTTP/?node=7&cal=auto&calstops=0,126" >"$T/cal.html" &
CH=$!; PIDS+=($CH)
wait_for 20 clients || fail "the page did not open its event stream"
"$NODE_SIM" --recording "$T/calibration.csv.gz" --tcp "$ADDR" --node-id 7 --speed 30 \
  --chip-error hard_iron=${HARD[0]},${HARD[1]},${HARD[2]} --chip-error soft_iron=1.08,0.05,-0.04,0.92,0.03,1.05 \
  2>"$T/sim.err" &
SIM=$!; PIDS+=($SIM)
rc=0; wait_pid 40 "$CH" || rc=$?
expect_eq "$rc" 0 "chromium exit status"
[ "$(stat -c %s "$SHOT")" -gt 20000 ] || fail "screenshot $SHOT looks empty"
echo "screenshot: $SHOT"
grep -q 'data-closed="true"' "$T/cal.html" || fail "the page saw no final result: $(grep -o '<section id="cal-panel"[^>]*>' "$T/cal.html")"
panel=$(grep -o '<section id="cal-panel"[^>]*>' "$T/cal.html" | sed 's/&amp;/\&/g')
echo "$panel"
attr() { echo "$panel" | sed -n "s/.* data-$1=\"\\([^\"]*\\)\".*/\\1/p"; }
grep "reply:" "$T/recv.err" | cut -c1-200

# The coverage shown rose during the tumble, from below 30 % to at least 75 % (the node's need).
echo "$(attr coverage-seen)" | awk -F, '{ lo = 101; hi = -1; for (i = 1; i <= NF; ++i) { if ($i < lo) lo = $i; if ($i > hi) hi = $i }
  if (NF < 5 || lo >= 30 || hi < 75) { print "coverage seen " $0; exit 1 } }' || fail "the coverage shown did not rise to 75 %"
[ -n "$(attr missing-seen)" ] || fail "no missing directions shown"
echo "$(attr missing-seen)" | grep -Eq '(^|[ ,|])[+-][xyz]([ ,|]|$)' || fail "missing directions not named: $(attr missing-seen)"
expect_eq "$(attr report-ok)" "refused,ok" "the two results"
reports=$(attr reports)
refusal=${reports% | *}
ok=${reports#* | }
echo "$refusal" | grep -Eq '^failed: [a-z-]+: .*missing [+-][xyz]' || fail "the refusal is not shown with what is missing: $refusal"
echo "$ok" | grep -q 'hard_uT=' || fail "the fit is not shown: $ok"
grep -q "reply: ok [0-9]* cal mag stop hard_uT=" "$T/recv.err" || fail "the shown fit is not the node's reply"
shown=$(echo "$ok" | sed -n 's/.*hard_uT=\([-0-9.,]*\).*/\1/p')
awk -v s="$shown" -v h="${HARD[*]}" 'BEGIN { split(s, a, ","); split(h, b, " "); d = 0
  for (i = 1; i <= 3; ++i) { e = a[i] - b[i]; if (e < 0) e = -e; if (e > d) d = e }
  print "hard iron shown " s ", truth " h ", error " d " uT"; exit !(d < 1.0) }' || fail "hard iron shown is not the chip's"
# The node's fit next to the host's (the same calib code on the raw block, in 1/64 µT steps,
# from the POST on rather than from the command's arrival): hard iron within 0.5 µT, the
# fit's coverage (calibrated frame) within 5 points. The node's status was shown meanwhile.
attr session-node-status | sed 's/.* | //' | grep -q '^cal mag status points=[0-9]* coverage_pct=' || fail "the node's status is not shown: $(attr session-node-status)"
node_pct=$(echo "$ok" | sed -n 's/.* coverage_pct=\([0-9]*\).*/\1/p')
host=$(attr session-host-fit | sed 's/.* | //')
echo "host fit: $host"
host_hard=$(echo "$host" | sed -n 's/^ok: .*; hard_uT=\([-0-9.,]*\)$/\1/p')
host_pct=$(echo "$host" | sed -n 's/.* coverage \([0-9]*\)%.*/\1/p')
[ -n "$host_hard" ] && [ -n "$host_pct" ] || fail "the host's fit is not shown: $host"
awk -v s="$shown" -v h="$host_hard" -v np="$node_pct" -v hp="$host_pct" 'BEGIN { split(s, a, ","); split(h, b, ",")
  d = 0; for (i = 1; i <= 3; ++i) { e = a[i] - b[i]; if (e < 0) e = -e; if (e > d) d = e }
  c = np - hp; if (c < 0) c = -c
  print "node vs host: hard iron " d " uT apart; fit coverage " np " vs " hp " %"; exit !(d < 0.5 && c <= 5) }' \
  || fail "the host's calibrator (the same code, on the raw block) disagrees with the node's"

# The skeleton view: the refusal with marg-recv's reason, no row, node 8 without frames.
refused=$(sed -n 's/^marg-recv: body: \(.*\); no joint angles$/\1/p' "$T/recv.err")
[ -n "$refused" ] || fail "marg-recv did not refuse the pose: $(grep 'body:' "$T/recv.err")"
step=$(grep -o '<p id="body-step" class="step" data-state="refused">[^<]*</p>' "$T/cal.html" | sed 's/&amp;/\&/g')
expect_eq "$step" "<p id=\"body-step\" class=\"step\" data-state=\"refused\">pose refused: $refused; no joint angles (calibrate now to try again)</p>" "the refusal shown"
grep -q '<section id="body-panel" data-state="refused" data-t="" data-rows="0" data-drawn="0" data-poses="0,1" data-steps="">' "$T/cal.html" \
  || fail "skeleton view after a refusal: $(grep -o '<section id="body-panel"[^>]*>' "$T/cal.html")"
grep -q '<tr data-node="8" data-link="" data-live="none" data-clock="none"><td>forearm_r</td><td>8</td><td>no frames</td>' "$T/cal.html" \
  || fail "node 8 not shown without frames: $(grep -o '<tr data-node="8" data-link[^>]*>' "$T/cal.html")"

kill -TERM "$RECV"
rc=0; wait_pid 10 "$RECV" || rc=$?
expect_eq "$rc" 3 "marg-recv exit status after SIGTERM (3: --body's pose refused)"
echo "skeleton view: $step"
echo "PASS: calibration panel: refused, then coverage shown rose to $(attr session-coverage | cut -d, -f2) %, missing shown, fitted (hard iron $shown)"
