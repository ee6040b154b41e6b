#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs what is needed, builds,
# and starts the whole system on this machine - aibo-sim (the simulated robot
# in its dog yard), aibod (the learner), rcode-bridge between them and the
# aibo-dash dashboard - then waits until Ctrl-C, which stops them all.
#
# Environment: AIBO_STATE_DIR (default ~/.local/share/aibod), AIBO_ADDR
# (default 127.0.0.1:50051), AIBO_ROBOT (default 127.0.0.1:21002),
# AIBO_SIM_CONTROL (default 127.0.0.1:21003), AIBO_DASH (default
# 127.0.0.1:8080). With AIBO_ROBOT pointing at a
# real AIBO and AIBO_NO_SIM=1, no simulator is started.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh --target aibod aibo-sim rcode-bridge aiboctl aibo-joy aibo-dash aibo-demo

state="${AIBO_STATE_DIR:-$HOME/.local/share/aibod}"
addr="${AIBO_ADDR:-127.0.0.1:50051}"
robot="${AIBO_ROBOT:-127.0.0.1:21002}"
control="${AIBO_SIM_CONTROL:-127.0.0.1:21003}"
dash="${AIBO_DASH:-127.0.0.1:8080}"
mkdir -p "$state"

pids=()
stop() {
  trap - INT TERM EXIT
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap stop INT TERM EXIT

if [ "${AIBO_NO_SIM:-0}" != 1 ]; then
  ./build/rcode_bridge/aibo-sim --port "${robot##*:}" --control-listen "$control" &
  pids+=($!)
fi
./build/server/aibod --config deploy/aibod.toml --state-dir "$state" --listen "$addr" &
pids+=($!)
./build/rcode_bridge/rcode-bridge --robot "$robot" --aibod "$addr" \
  --actions deploy/actions-ers210.toml &
pids+=($!)
sim_flag=()
[ "${AIBO_NO_SIM:-0}" != 1 ] && sim_flag=(--sim "$control")
./build/clients/dash/aibo-dash --listen "$dash" --addr "$addr" "${sim_flag[@]}" &
pids+=($!)

sleep 1
cat <<MSG

aibo-learn is running: aibod on $addr (store in $state), the robot on $robot,
the dashboard on http://$dash/. Teach it from another terminal, for example:
  ./build/clients/aiboctl/aiboctl --addr $addr status
  ./build/clients/aiboctl/aiboctl --addr $addr mode set teach
  ./build/clients/joy/aibo-joy --addr $addr --keyboard
  ./build/clients/aiboctl/aiboctl --addr $addr watch
Ctrl-C stops everything.
MSG
wait -n "${pids[@]}"
