#!/usr/bin/env bash
# experiments/failures on a kept log directory written by hand: only evaluation
# episodes count, reasons with parentheses survive, and the markers are read.
set -euo pipefail
failures="$1"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
mkdir -p "$dir/seed-1" "$dir/seed-2"
cat > "$dir/seed-1/episodes.log" <<'LOG'
round 1 teach [ball near] SUCCESS (completed 'ball near') fb: sit_down* sing_happy_song*
round 1 online [ball far] FAILURE (sit_down is wrong while 'ball far') fb-wrong: sit_down*
round 1 evaluate [ball far] FAILURE (sit_down is wrong while 'ball far'): walk_forward* sit_down*
round 1 evaluate [ball near] SUCCESS (completed 'ball near'): sit_down* sing_happy_song*
round 2 evaluate [ball out of view] FAILURE (look_up where 'ball near' wants sit_down): turn_left turn_left* look_up?*
LOG
cat > "$dir/seed-2/episodes.log" <<'LOG'
round 1 evaluate [ball far] FAILURE (the robot ended the episode itself (a negative final state) before the behaviour was complete): walk_forward~*
round 1 evaluate [ball far] FAILURE (sit_down is wrong while 'ball far'): sit_down*
LOG
expected="failed evaluations: 4 of 5
the failing action was chosen:
      2  its preferred action
      1  exploring (~)
      1  with no preference (?)
reasons:
      2  sit_down is wrong while 'ball far'
      1  look_up where 'ball near' wants sit_down
      1  the robot ended the episode itself (a negative final state) before the behaviour was complete"
got="$(bash "$failures" "$dir")"
if [ "$got" != "$expected" ]; then
  echo "unexpected tally:"; echo "$got"; exit 1
fi
# A directory without logs is refused, naming it.
if err="$(bash "$failures" "$dir/seed-1" 2>&1)"; then
  echo "a directory without seed logs was accepted"; exit 1
fi
case "$err" in *"$dir/seed-1"*) ;; *) echo "error does not name the directory: $err"; exit 1 ;; esac
echo ok
