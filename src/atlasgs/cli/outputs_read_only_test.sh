#!/usr/bin/env bash
# Every command that writes into a read-only folder: a clear error naming the path it could not
# write and why, exit != 0, before any long work, and the folder left exactly as it was. Root
# ignores permissions, so as root the commands run as `nobody` (setpriv); where that cannot run the
# binary, the test is skipped (exit 77). Usage: outputs_read_only_test.sh <atlasgs>
set -u
bin="$(readlink -f "$1")"
tmp="$(mktemp -d)"
trap 'chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT
chmod 755 "$tmp"
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

as_user=()
if [ "$(id -u)" -eq 0 ]; then
  as_user=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  "${as_user[@]}" "$bin" --help >/dev/null 2>&1 || { echo "SKIP: cannot run $bin as nobody"; exit 77; }
fi

"$bin" synth "$tmp/scene" --scene room --views 4 --width 48 --height 36 >/dev/null 2>&1 || { echo "FAIL: synth"; exit 1; }
"$bin" train "$tmp/scene" --preset test -o "$tmp/run" >"$tmp/train.log" 2>&1 || { cat "$tmp/train.log"; echo "FAIL: train"; exit 1; }
chmod -R a+rX "$tmp/scene" "$tmp/run"
chmod -R a-w "$tmp/run"
if [ "$(id -u)" -ne 0 ] && touch "$tmp/run/probe" 2>/dev/null; then
  echo "SKIP: chmod does not make $tmp/run read-only here"; exit 77
fi
fingerprint() { (cd "$tmp/run" && find . -type f -print0 | sort -z | xargs -0 md5sum; find . | sort); }
before="$(fingerprint)"

# name | command; each writes its output into the read-only run folder
checks=(
  "mesh|mesh $tmp/run -o $tmp/run/mesh.ply"
  "export-splats|export-splats $tmp/run -o $tmp/run/splats.ply"
  "render|render $tmp/run -o $tmp/run/renders --split train"
  "report|report $tmp/run"
  "eval|eval --mesh $tmp/scene/gt/mesh.ply --gt $tmp/scene/gt/mesh.ply -o $tmp/run/metrics.json"
  "structure-stats|structure-stats $tmp/run -o $tmp/run/stats.json"
  "train --resume|train $tmp/scene -o $tmp/run --resume --max-steps 1000"
  "train (new run)|train $tmp/scene --preset test -o $tmp/run/new"
  "synth|synth $tmp/run/scene2 --scene room --views 4 --width 48 --height 36"
)
for c in "${checks[@]}"; do
  IFS='|' read -r name cmd <<<"$c"
  start=$SECONDS
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=1 "${as_user[@]}" "$bin" $cmd >"$tmp/out.log" 2>&1
  rc=$?
  [ $rc -ne 0 ] || fail "$name into a read-only folder exited 0"
  msg="$(grep -o 'error: .*' "$tmp/out.log" | head -1)"
  case "$msg" in
    *"$tmp/run"*[Pp]ermission\ denied*) ;;
    *) fail "$name: no error naming the folder and the reason: ${msg:-$(tail -2 "$tmp/out.log")}" ;;
  esac
  # --resume would train up to 1000 steps before a late write failed.
  [ $((SECONDS - start)) -lt 60 ] || fail "$name took $((SECONDS - start)) s before it failed"
  [ "$(fingerprint)" = "$before" ] || fail "$name changed the read-only folder"
  echo "$name: exit $rc, $msg"
done
[ $failures -eq 0 ] && echo "all read-only output checks passed" || echo "$failures failures"
exit $((failures > 0))
