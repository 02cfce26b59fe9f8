#!/usr/bin/env bash
# Screenshots of a dora-bt recording in the real Rerun Viewer (native, software Vulkan under
# Xvfb), as a user sees it: one PNG at the moment it opens and one per fraction of the timeline.
#
# usage: docs/viewer-shots.sh FILE.rrd OUTDIR [FRACTION ...]      (default fractions: 0.05 0.5 1.0)
# needs: Debian's xvfb mesa-vulkan-drivers libgl1-mesa-dri x11-utils imagemagick xdotool, and the
#        `rerun` viewer (pip's rerun-sdk installs it beside python).
# How it works: no Composite extension on the X server (with it the window captures black); egui
# takes a click only after the pointer moved inside the window; the timeline's scrubber positions
# below fit the 1600x1000 window the viewer is opened at.
set -eu
rrd=$1; out=$2; shift 2; fracs=${*:-0.05 0.5 1.0}
viewer=${RERUN:-$(command -v rerun || echo "$(dirname "$(command -v python3)")/rerun")}
for tool in Xvfb xdotool import "$viewer"; do
  command -v "$tool" >/dev/null || { echo "viewer-shots: $tool is missing" >&2; exit 3; }
done
mkdir -p "$out"; xdg=$(mktemp -d); chmod 700 "$xdg"
disp=:$((90 + RANDOM % 9))
Xvfb "$disp" -screen 0 1920x1080x24 -nolisten tcp -extension Composite & xvfb=$!
pid=""
trap 'kill $pid $xvfb 2>/dev/null; rm -rf "$xdg"' EXIT
sleep 2
export DISPLAY=$disp WGPU_BACKEND=vulkan XDG_RUNTIME_DIR=$xdg
"$viewer" --port $((9800 + RANDOM % 100)) --window-size 1600x1000 "$rrd" >/dev/null 2>&1 & pid=$!
sleep 15
click() { xdotool mousemove "$1" "$2"; sleep 0.5; xdotool mousemove $(($1 + 1)) "$2"; sleep 0.5; xdotool click 1; sleep 0.5; xdotool mousemove 1800 500; sleep 4; }
import -window root -crop 1600x1000+0+0 "$out/at-open.png"
click 28 985   # pause the playback
for f in $fracs; do
  x=$(python3 -c "print(int((290 + $f * 1005) / 0.868))")
  click "$x" 985
  import -window root -crop 1600x1000+0+0 "$out/at-$f.png"
done
echo "wrote $(ls "$out"/*.png | wc -l) screenshots in $out"
