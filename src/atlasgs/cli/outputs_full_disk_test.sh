#!/usr/bin/env bash
# The outputs of `mesh`, `export-splats`, `render` and `report` on a full disk (a file-size limit of
# 1 KB, far below each output): a clear error naming the file, exit != 0, the previous output left
# byte for byte as it was, and no temporary file behind. Usage: outputs_full_disk_test.sh <atlasgs>
set -u
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

"$bin" synth "$tmp/scene" --scene room --views 4 --width 48 --height 36 >/dev/null 2>&1 || { echo "FAIL: synth"; exit 1; }
"$bin" train "$tmp/scene" --preset test -o "$tmp/run" >"$tmp/train.log" 2>&1 || { cat "$tmp/train.log"; echo "FAIL: train"; exit 1; }

# name | command | the output it replaces (a file, or a folder whose files are compared)
checks=(
  "mesh|mesh $tmp/run -o $tmp/run/mesh.ply|$tmp/run/mesh.ply"
  "export-splats|export-splats $tmp/run -o $tmp/run/splats.ply|$tmp/run/splats.ply"
  "render|render $tmp/run -o $tmp/renders --split train|$tmp/renders"
  "report|report $tmp/run|$tmp/run/report.html"
)
for c in "${checks[@]}"; do
  IFS='|' read -r name cmd out <<<"$c"
  # shellcheck disable=SC2086
  "$bin" $cmd >"$tmp/$name.ok.log" 2>&1 || { cat "$tmp/$name.ok.log"; fail "$name without a limit"; continue; }
  [ -e "$out" ] || { fail "$name wrote no $out"; continue; }
  rm -rf "$tmp/before" && cp -r "$out" "$tmp/before"
  # shellcheck disable=SC2086
  (ulimit -f 1; exec "$bin" $cmd) >"$tmp/$name.full.log" 2>&1
  rc=$?
  [ $rc -ne 0 ] || fail "$name on a full disk exited 0"
  grep -q "error: .*: write error (disk full" "$tmp/$name.full.log" ||
    fail "$name: no clear error on a full disk: $(tail -2 "$tmp/$name.full.log")"
  if [ -d "$out" ]; then
    # A render replaces file by file: every file is the previous one or a complete new one (the
    # renders are deterministic, so the same bytes), never a part.
    diff -r -q "$tmp/before" "$out" >/dev/null || fail "$name: $out changed after the failed write"
  else
    cmp -s "$tmp/before" "$out" || fail "$name: $out changed after the failed write"
  fi
  left="$(find "$tmp/run" "$tmp/renders" -name '*.tmp' 2>/dev/null)"
  [ -z "$left" ] || fail "$name left temporary files: $left"
  echo "$name: exit $rc, $(grep -o 'error: .*' "$tmp/$name.full.log" | head -1)"
done
[ $failures -eq 0 ] && echo "all full-disk output checks passed" || echo "$failures failures"
exit $((failures > 0))
