#!/bin/sh
# The board test inside the arm64 systemd root (tests/hil/run-board; run as root by the root's
# osteon-board-hook.service from the second disk, output on the serial console). Prints
# BOARD-CHECK <name> PASS|FAIL <detail> (at <uptime> s), BOARD-INFO lines and one
# BOARD-RESULT PASS|FAIL. No fixed waits: every wait is a bounded poll (wait_for) of the condition
# the next check tests; the only sleeps are the 1 s windows that count pose lines and the settle
# time of the RSS figure without mlockall.
B=/run/board
fail=0
say() { echo "BOARD-$*"; }
check() {  # check NAME DETAIL COMMAND...
  n=$1 d=$2
  shift 2
  if "$@"; then say "CHECK $n PASS $d (at $(up) s)"; else say "CHECK $n FAIL $d (at $(up) s)"; fail=1; fi
}
up() { cut -d' ' -f1 /proc/uptime; }
# Uptime in hundredths of a second (shell only: every program started under emulation costs).
up_cs() { read -r u _ </proc/uptime; echo "${u%.*}${u#*.}"; }
wait_for() {  # wait_for SECONDS COMMAND...: polls COMMAND until it succeeds, at most SECONDS
  end=$(($(up_cs) + $1 * 100))
  shift
  while :; do
    "$@" && return 0
    [ "$(up_cs)" -lt "$end" ] || return 1
    sleep 0.1
  done
}
prop() { systemctl show -p "$1" --value osteon; }
status_of() { awk -v k="$2:" '$1 == k {print $2}' "/proc/$1/status"; }
# The knee angle (degrees) of the last complete pose line: the rotation between thigh_l and shin_l.
knee() {
  tail -n 2 /var/lib/osteon/poses.jsonl | sed -n 1p | jq -r '
    [.bones[] | select(.name == "thigh_l") | .rotation][0] as $a |
    [.bones[] | select(.name == "shin_l") | .rotation][0] as $b |
    (($a[0]*$b[0] + $a[1]*$b[1] + $a[2]*$b[2] + $a[3]*$b[3]) | if . < 0 then -. else . end | if . > 1 then 1 else . end) |
    (2 * acos) * 180 / 3.141592653589793 | . * 1000 | round / 1000'
}
near() { awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN { if (a == "") exit 1; d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; }
knee_near() { near "$(knee 2>/dev/null)" "$1" "$2"; }
# Pose lines written, and CAN frames the mock sent on vcan0, in one second: "LINES FRAMES".
frames() { cat /sys/class/net/vcan0/statistics/tx_packets; }
pose_rate() {
  a=$(wc -l </var/lib/osteon/poses.jsonl) f=$(frames)
  sleep 1
  echo "$(($(wc -l </var/lib/osteon/poses.jsonl) - a)) $(($(frames) - f))"
}
say "INFO system $(systemctl is-system-running) at $(up) s, kernel $(uname -r) $(uname -m)"
ip link add dev vcan0 type vcan && ip link set up vcan0
check dpkg-install "dpkg -i $(basename $B/osteon_*_arm64.deb) (its Depends from the root, no network)" \
  sh -c "dpkg -i $B/osteon_*_arm64.deb >/tmp/dpkg.log 2>&1 || { cat /tmp/dpkg.log; false; }"
if [ -f $B/osteon.service.override ]; then
  cp $B/osteon.service.override /etc/systemd/system/osteon.service
  say "INFO the package's unit replaced by the test's override (OSTEON_BOARD_UNIT)"
fi
mkdir -p /etc/osteon /etc/systemd/system/osteon.service.d
cp $B/mannequin.toml /etc/osteon/mannequin.toml
cp $B/calibration-a.toml /etc/osteon/calibration.toml
# Tests only: SIGUSR2 stalls the loop (the watchdog check below).
printf '[Service]\nExecStart=\nExecStart=/usr/bin/osteon run /etc/osteon/mannequin.toml -q --test-stall-signal\n' \
  >/etc/systemd/system/osteon.service.d/test-stall.conf
systemctl daemon-reload
# The mannequin: the mock on vcan0, every joint held neutral; it starts when poses come out.
cp $B/osteon-mock-mannequin /usr/local/bin/
taskset 1 osteon-mock-mannequin drive $B/mock.toml --log /tmp/mock-log.json --wait-for /var/lib/osteon/poses.jsonl \
  --hold 1000 >/tmp/mock.out 2>/tmp/mock.err &
mock_pid=$!
wait_for 30 grep -q ready /tmp/mock.out || { say "INFO the mock did not get ready"; cat /tmp/mock.err; }
t=$(up)
systemctl enable --now osteon >/tmp/enable.log 2>&1
say "INFO systemctl enable --now osteon returned $? after $(awk -v a="$t" -v b="$(up)" 'BEGIN{print b - a}') s (Type=notify: after READY=1)"
check unit-active "$(systemctl is-active osteon), status '$(prop StatusText)'" test "$(systemctl is-active osteon)" = active
check ready-after-first-cycle "READY=1 sent after the first cycle (journal)" \
  sh -c 'journalctl -u osteon -o cat | grep -q "READY=1 sent (first cycle completed)"'
pid=$(prop MainPID)
# The loop thread: the one thread of osteon under SCHED_FIFO.
loop=$(ps -L -o tid=,cls=,rtprio= -p "$pid" | awk '$2 == "FF"')
tid=$(echo "$loop" | awk 'NR == 1 {print $1}')
prio=$(echo "$loop" | awk 'NR == 1 {print $3}')
check sched-fifo "loop thread $tid: $(chrt -p "$tid" 2>/dev/null | tr '\n' ' ')" test -n "$tid" -a "$(echo "$loop" | wc -l)" = 1
check rt-priority "SCHED_FIFO priority $prio, configured 80" test "$prio" = 80
uid=$(status_of "$pid" Uid)
gid=$(status_of "$pid" Gid)
# A dynamic user has no passwd entry (no nss-systemd in this root): ps shows the bare uid.
check dynamic-user "uid $uid gid $gid ($(ps -o user= -p "$pid"), DynamicUser=$(prop DynamicUser)), in systemd's dynamic range 61184-65519, not root" \
  sh -c "[ -n '$uid' ] && [ $uid -ge 61184 ] && [ $uid -le 65519 ] && [ '$gid' = '$uid' ] && [ $(prop DynamicUser) = yes ]"
capeff=$(awk '/^CapEff:/ {print $2}' /proc/$pid/task/${tid:-$pid}/status)
capbnd=$(awk '/^CapBnd:/ {print $2}' /proc/$pid/task/${tid:-$pid}/status)
check capabilities "CapEff $capeff CapBnd $capbnd (CAP_SYS_NICE|CAP_IPC_LOCK = 0000000000804000)" \
  test "$capeff" = 0000000000804000 -a "$capbnd" = 0000000000804000
rss=$(status_of "$pid" VmRSS)
lck=$(status_of "$pid" VmLck)
check mlockall "VmLck $lck kB of VmRSS $rss kB, no mlockall warning" \
  sh -c "[ ${lck:-0} -gt 0 ] && [ ${lck:-0} -ge $((${rss:-1} * 9 / 10)) ] && ! journalctl -u osteon -o cat | grep -q 'mlockall failed'"
say "INFO rss_kb_mlockall $rss vmlck_kb $lck"
# The mock starts sending once the poses file is not empty; the knee is then the neutral one.
wait_for 10 knee_near 0 0.2
k0=$(knee)
set -- $(pose_rate)
check poses "$1 pose lines in 1 s to the local reader, the mock sent $2 CAN frames on vcan0; knee_l $k0 deg (neutral: 0)" \
  sh -c "[ $1 -gt 50 ] && [ $2 -gt 50 ] && awk -v k='$k0' 'BEGIN { exit !(k != \"\" && k <= 0.2) }'"
# Reload: a new calibration, 10 degrees on the knee; the loop keeps running (same pid).
cp $B/calibration-b.toml /etc/osteon/calibration.toml.new && mv /etc/osteon/calibration.toml.new /etc/osteon/calibration.toml
t=$(up)
systemctl reload osteon
wait_for 10 knee_near 10 0.2
k1=$(knee)
tr=$(awk -v a="$t" -v b="$(up)" 'BEGIN{print b - a}')
pid_now=$(prop MainPID)
status=$(prop StatusText)   # osteon's READY=1 after the reload: STATUS=calibration reloaded
reloaded() { near "$k1" 10 0.2 && [ "$pid_now" = "$pid" ] && [ "$status" = "calibration reloaded" ]; }
check reload "knee_l $k0 -> $k1 deg ${tr} s after systemctl reload (new zero: 10 deg), pid $pid -> $pid_now, status '$status'" \
  reloaded
errs=$(journalctl -u osteon -p err -o cat | wc -l)
check journal-no-err "$errs messages at err or worse about osteon so far" test "$errs" = 0
[ "$errs" = 0 ] || journalctl -u osteon -p err -o cat | sed 's/^/BOARD-INFO journal: /'
# The watchdog: the loop stalls (SIGUSR2, --test-stall-signal); the pings stop; systemd kills and
# restarts the service.
restarts=$(prop NRestarts)
t=$(up)
kill -USR2 "$pid"
# Restarted: active again with another main pid (one systemctl per poll: each costs under TCG).
restarted() {
  s=$(systemctl show -p MainPID -p ActiveState osteon)
  case "$s" in *ActiveState=active*) ;; *) return 1 ;; esac
  p=${s#*MainPID=}
  p=${p%%[!0-9]*}
  [ -n "$p" ] && [ "$p" != 0 ] && [ "$p" != "$pid" ]
}
wait_for 40 restarted
t2=$(up)
pid2=$(prop MainPID)
restarts2=$(prop NRestarts)
active2=$(systemctl is-active osteon)
wd=$(journalctl -u osteon -o cat | grep -c 'Watchdog timeout')
check watchdog-restart "loop stalled at $t s; 'Watchdog timeout' x$wd; restarts $restarts -> $restarts2; pid $pid -> $pid2, $active2 at $t2 s" \
  sh -c "[ $wd -ge 1 ] && [ $restarts2 -gt $restarts ] && [ $pid2 != $pid ] && [ $pid2 != 0 ] && [ $active2 = active ]"
wait_for 10 test -s /var/lib/osteon/poses.jsonl
set -- $(pose_rate)
check poses-after-restart "$1 pose lines in 1 s, $2 CAN frames from the mock" test "$1" -gt 50
systemctl stop osteon
summary_of() { journalctl -u osteon -o cat _PID=$pid2 | grep 'cycles,.*wake-up latency' | tail -n 1; }
wait_for 10 sh -c "journalctl -u osteon -o cat _PID=$pid2 | grep -q 'cycles,.*wake-up latency'"
summary=$(summary_of)
check clean-stop "$(systemctl is-active osteon), exit code $(prop ExecMainCode)/$(prop ExecMainStatus), result $(prop Result)" \
  sh -c "[ \"\$(systemctl is-active osteon)\" = inactive ] && [ $(prop ExecMainStatus) = 0 ] && [ $(prop Result) = success ] && [ -n '$summary' ]"
say "INFO latency ${summary#osteon: }"
# The whole run, restart and stop included: nothing osteon's own processes logged (not systemd's
# notes about the unit, such as the deliberate watchdog timeout) is at err or worse.
errs=$(journalctl _SYSTEMD_UNIT=osteon.service -p err -o cat | wc -l)
check journal-no-err-from-osteon "$errs messages at err or worse from osteon's processes (both runs, stop included)" test "$errs" = 0
[ "$errs" = 0 ] || journalctl _SYSTEMD_UNIT=osteon.service -p err -o cat | sed 's/^/BOARD-INFO journal: /'
kill "$mock_pid" 2>/dev/null
# Without mlockall, for the sizes table: the same binary and config as an unprivileged user
# without CAP_IPC_LOCK (mlockall fails: a warning) and no outputs.
sed '/^\[outputs.poses\]/,/^path = /d' /etc/osteon/mannequin.toml >/tmp/nolock.toml
cp /etc/osteon/calibration.toml /tmp/calibration.toml && sed -i 's|/etc/osteon/calibration.toml|/tmp/calibration.toml|' /tmp/nolock.toml
chmod 644 /tmp/nolock.toml /tmp/calibration.toml
setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all /usr/bin/osteon run /tmp/nolock.toml -q --seconds 3 2>/tmp/nolock.err &
np=$!
# Settle: its loop runs (the figure is the running loop's, not the start-up's).
wait_for 5 grep -q "^VmRSS:" /proc/$np/status
sleep 1.5
say "INFO rss_kb_no_mlockall $(status_of "$np" VmRSS) vmlck_kb $(status_of "$np" VmLck) ($(grep -c 'mlockall failed' /tmp/nolock.err) mlockall warning)"
wait
if [ $fail -eq 0 ]; then say "RESULT PASS"; else journalctl -u osteon -o cat | tail -n 30 | sed 's/^/BOARD-INFO journal: /'; say "RESULT FAIL"; fi
sync
