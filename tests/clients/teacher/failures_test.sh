#!/usr/bin/env bash
# experiments/failures on a kept log directory written by hand: only evaluation
# episodes count as evaluations, reasons with parentheses survive, the markers
# are read, and failed demonstrations and deleted entries are counted.
set -euo pipefail
failures="$1"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
mkdir -p "$dir/seed-1" "$dir/seed-2"
cat > "$dir/seed-1/episodes.log" <<'LOG'
round 1 teach [ball near] SUCCESS (completed 'ball near') fb: sit_down* sing_happy_song*
round 1 online [ball far] FAILURE (sit_down is wrong while 'ball far') fb-wrong: sit_down*
round 1 teach [ball far] FAILURE (out of the yard for 4 actions): walk_forward walk_forward
round 1 combined [ball near] FAILURE (look_up where 'ball near' wants sing_happy_song) removed: sit_down* look_up*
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
      1  the robot ended the episode itself (a negative final state) before the behaviour was complete
the person's demonstrations failed: 1 of 2
final entries the person deleted: 1"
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
