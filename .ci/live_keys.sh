#!/usr/bin/env bash
# Issue 16, driven as a person would under Xvfb (run inside xvfb-run by .ci/run): the viewer
# starts on the Earth; eight presses of M must change the frame visibly within half a second,
# P must put "mars" in the title within a second, and Escape must exit 0.
# Usage: .ci/live_keys.sh BINARY SCRATCH_DIR
set -euo pipefail
bin="$1"
dir="$2"
mkdir -p "$dir"
"$bin" view --size 640x360 >"$dir/view.log" 2>&1 &
viewer=$!
win=""
for _ in $(seq 1 600); do
  win="$(xdotool search --name 'skyscatter - ' 2>/dev/null | head -n 1 || true)"
  if [ -n "$win" ] && xdotool getwindowname "$win" | grep -q 'Bruneton tables'; then break; fi
  win=""
  sleep 0.5
done
[ -n "$win" ] || { cat "$dir/view.log"; echo "the viewer showed no frame"; exit 1; }
xdotool windowfocus "$win"
sleep 1
xwd -silent -id "$win" >"$dir/before.xwd"
for _ in 1 2 3 4 5 6 7 8; do
  # A person's key press: down, held a few frames, up.
  xdotool keydown m; sleep 0.03; xdotool keyup m; sleep 0.02
done
# Half a second after the last press, counting the capture (xwd; converted afterwards).
start=$(date +%s%N)
sleep 0.3
xwd -silent -id "$win" >"$dir/after-m.xwd"
elapsed_ms=$(( ($(date +%s%N) - start) / 1000000 ))
/usr/bin/convert "xwd:$dir/before.xwd" "$dir/before.png"
/usr/bin/convert "xwd:$dir/after-m.xwd" "$dir/after-m.png"
changed=$(/usr/bin/compare -metric AE -fuzz 2% "$dir/before.png" "$dir/after-m.png" null: 2>&1 || true)
changed=${changed%% *}
echo "live keys: 8 presses of M: $changed of 230400 pixels changed by more than 2 % $elapsed_ms ms after the last"
if [ "${changed%.*}" -lt 2304 ] || [ "$elapsed_ms" -gt 500 ]; then
  echo "live keys: M did not change the frame visibly within half a second"
  kill "$viewer" 2>/dev/null || true
  exit 1
fi
start=$(date +%s%N)
xdotool keydown p; sleep 0.03; xdotool keyup p
title=""
while [ $(( ($(date +%s%N) - start) / 1000000 )) -lt 1000 ]; do
  title="$(xdotool getwindowname "$win")"
  case "$title" in *mars*) break ;; esac
  sleep 0.02
done
elapsed_ms=$(( ($(date +%s%N) - start) / 1000000 ))
echo "live keys: title after P ($elapsed_ms ms): $title"
case "$title" in *mars*) ;; *) echo "live keys: P did not show mars in the title within a second"; kill "$viewer"; exit 1 ;; esac
xdotool keydown Escape; sleep 0.05; xdotool keyup Escape
status=0
wait "$viewer" || status=$?
echo "live keys: Escape, exit code $status"
[ "$status" -eq 0 ]
