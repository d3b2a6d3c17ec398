#!/usr/bin/env bash
# The live page's calibration panel over BLE: POST /api/cal/mag/start and /stop on marg-recv
# --ble --http send `raw on` (the stream has no raw block), `cal mag start`, `cal mag status`
# (once a second) and `cal mag stop`, `raw off` as command frames by write-without-response;
# the stand-in decodes each one and answers with a reply frame: "ok" and the command's text,
# except `cal mag status` (a node's status fields) and `cal mag stop` (a node's refusal,
# reason "failed"). marg-recv matches the replies to the session, and the page's `cal` events
# (read here from /events as the page reads them) must carry what the node answered, as it
# answered it: the session's states in order, the status line, the refusal and report_ok.
source "$(dirname "$0")/ble_lib.sh"
STATUS="cal mag status points=17 coverage_pct=42 missing=+z,-y samples=321 ready=0"
REFUSAL="under-covered: 71% (needs 80%), missing +z"
start_bus
start_bluez --stream "$STREAM" --bytes $((1 + 100 * FRAME)) --reply \
  --answer "cal mag status=0:$STATUS" --answer "cal mag stop=9:$REFUSAL"
"$MARG_RECV" --ble MARG-1 --http 127.0.0.1:0 --duration 30 2>"$T/recv.err" &
RECV=$!; PIDS+=($RECV)
wait_for 10 grep -q "live view on" "$T/recv.err" || fail "marg-recv serves no live view"
HTTP=$(sed -n 's|.*live view on http://\([0-9.:]*\)/.*|\1|p' "$T/recv.err")
has_node() { get /api/state | grep -q '"nodes":\[{"id":1,'; }
wait_for 10 has_node || fail "no frames from the bridge"
# The page's event stream, from before the first POST to marg-recv's exit.
exec 4<>"/dev/tcp/${HTTP%:*}/${HTTP#*:}"
printf 'GET /events HTTP/1.0\r\nHost: x\r\n\r\n' >&4
cat <&4 >"$T/events" &
PIDS+=($!)
exec 4<&-
wait_for 5 grep -q "^event: calbins" "$T/events" || fail "no event stream"
expect_eq "$(post '/api/cal/mag/stop?node=1')" '{"error":"no calibration session runs"}' "stop before start"
expect_eq "$(post '/api/cal/mag/start?node=9')" '{"error":"no such node"}' "an unknown node"
post '/api/cal/mag/start?node=1' | grep -q '"state":"starting"' || fail "start not taken"
wait_for 5 grep -q "reply: ok 32770 $STATUS" "$T/recv.err" || fail "no status poll answered"
wait_for 5 grep -qF "\"node_status\":\"$STATUS\"" "$T/events" || fail "the node's status never reached the page"
post '/api/cal/mag/stop?node=1' | grep -q '"state":"stopping"' || fail "stop not taken"
wait_for 5 grep -q "reply: ok [0-9]* raw off" "$T/recv.err" || fail "raw off not answered"
wait_for 5 grep -q '"state":"done"' "$T/events" || fail "the session never reached done on the page"
kill -TERM "$RECV"
rc=0; wait_pid 10 "$RECV" || rc=$?
expect_eq "$rc" 0 "marg-recv exit status after SIGTERM"
grep '^COMMAND' "$T/bluez.log" | sed 's/^COMMAND //' > "$T/commands"
cat "$T/commands"
expect_eq "$(sed -n 1,3p "$T/commands" | tr '\n' ';')" "req=32768 text=raw on;req=32769 text=cal mag start;req=32770 text=cal mag status;" "the session's first commands"
expect_eq "$(tail -n 2 "$T/commands" | cut -d' ' -f2- | tr '\n' ';')" "text=cal mag stop;text=raw off;" "the session's last commands"
[ "$(grep -c "^WRITE .* type=command " "$T/bluez.log")" -ge 5 ] || fail "not written without response"
grep -q "reply: ok 32769 cal mag start" "$T/recv.err" || fail "start reply not printed"
grep -q "reply: nack [0-9]* failed $REFUSAL" "$T/recv.err" || fail "the refusal not printed as sent"
# The page's view of node 1's session: each state once, in order, and the node's own words.
awk 'prev == "event: cal" && /^data: \{"node":1,/ { print } { prev = $0 }' "$T/events" > "$T/cal_events"
sed 's/.*"state":"\([a-z]*\)".*/\1/' "$T/cal_events" | uniq | tr '\n' ' ' > "$T/states"
expect_eq "$(cat "$T/states")" "starting running stopping done " "the session's states on the page"
last=$(tail -n 1 "$T/cal_events")
echo "$last" | grep -qF "\"report\":\"failed: $REFUSAL\"" || fail "the refusal is not the page's report: $last"
echo "$last" | grep -qF '"report_ok":false' || fail "a refusal shown as a fit: $last"
echo "$last" | grep -qF "\"node_status\":\"$STATUS\"" || fail "the status line lost at the end: $last"
echo "$last" | grep -qF '"error":""' || fail "an error on a session whose commands all went out: $last"
expect_eq "$(ble_field "$T/recv.err" replies)" "$(wc -l < "$T/commands")" "replies counted"
echo "PASS: panel commands over BLE: $(wc -l < "$T/commands") command frames written, each answered; the page showed the node's status and refusal as sent"
