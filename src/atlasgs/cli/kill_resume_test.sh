#!/usr/bin/env bash
# Crash safety of `atlasgs train`: a run killed with SIGKILL at random moments (checkpoints are
# written every few iterations here, so many kills land inside a write) and resumed with --resume
# each time (a) resumes from the checkpoint `latest` named at the kill, (b) never reads a partial
# or damaged file, and (c) ends with a final checkpoint identical, byte for byte, to an
# uninterrupted run's. A damaged latest checkpoint is skipped with a warning naming it, and the run
# still ends identical. Usage: kill_resume_test.sh <atlasgs> [rounds]
set -u
bin="$1"
rounds="${2:-8}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

"$bin" synth "$tmp/scene" --scene room --views 4 --width 48 --height 36 >/dev/null 2>&1 || { echo "FAIL: synth"; exit 1; }
# Checkpoints every ~0.1 s of wall time; the same options for every run, so the files compare.
opts=(--preset test --set iterations=600 --set num_threads=1 --set checkpoint_minutes=0.0015)
train() { "$bin" train "$tmp/scene" "${opts[@]}" "$@"; }

# wait_for_iterations <log> <pid>: returns once the run logs its first iteration (start-up over)
# or has exited. Start-up (loading libtorch and the scene) takes from under a second on an idle
# machine to several on a busy CI runner, so the kills are timed from here, not from the launch.
wait_for_iterations() {
  while kill -0 "$2" 2>/dev/null && ! grep -q '^it ' "$1" 2>/dev/null; do sleep 0.02; done
}

train -o "$tmp/straight" >"$tmp/straight.log" 2>&1 &
pid=$!
wait_for_iterations "$tmp/straight.log" "$pid"
t0=$(date +%s.%N)
wait "$pid" || { cat "$tmp/straight.log"; echo "FAIL: straight run"; exit 1; }
t1=$(date +%s.%N)
train_s=$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')
final="$(cat "$tmp/straight/checkpoints/latest")"
echo "straight run: ${train_s} s after start-up, final $final"

# latest_named <run>: the checkpoint `latest` names, or "none".
latest_named() { if [ -f "$1/checkpoints/latest" ]; then cat "$1/checkpoints/latest"; else echo none; fi; }

run="$tmp/killed"
resume=()
for ((i = 1; i <= rounds; i++)); do
  before="$(latest_named "$run")"
  # A kill 0-25 % of an uninterrupted run's training time after this round's first iteration, so
  # that the rounds together cover the run; every 4th round is killed during start-up instead. The
  # binary itself runs in the background (not a subshell), so that the kill reaches it.
  delay=$(awk -v s="$RANDOM" -v t="$train_s" 'BEGIN { srand(s); print t * 0.25 * rand() }')
  "$bin" train "$tmp/scene" "${opts[@]}" -o "$run" "${resume[@]}" >"$tmp/round$i.log" 2>&1 &
  pid=$!
  if ((i % 4 == 0)); then delay=0.2; else wait_for_iterations "$tmp/round$i.log" "$pid"; fi
  sleep "$delay"
  kill -9 "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  resume=(--resume)
  if grep -q ": skipped, " "$tmp/round$i.log"; then fail "round $i met a damaged checkpoint: $(grep ': skipped, ' "$tmp/round$i.log")"; fi
  if [ "$before" != none ]; then
    if grep -q "resumed from" "$tmp/round$i.log"; then
      grep -q "resumed from $run/checkpoints/$before at" "$tmp/round$i.log" ||
        fail "round $i did not resume from $before: $(grep -E 'resumed|error' "$tmp/round$i.log" | head -3)"
    elif [ "$(latest_named "$run")" != "$before" ]; then  # killed while starting up: nothing may change
      fail "round $i was killed before resuming, yet latest moved from $before"
    fi
  elif [ -f "$run/config.json" ] && [ $i -gt 1 ]; then
    grep -q "starting the run from the beginning" "$tmp/round$i.log" || fail "round $i: no notice for a run without checkpoint"
  fi
  echo "round $i: killed after ${delay} s; latest before $before, after $(latest_named "$run")"
done
train -o "$run" --resume >"$tmp/last.log" 2>&1 || { cat "$tmp/last.log"; fail "final resume"; }
grep -q ": skipped, " "$tmp/last.log" && fail "the final resume met a damaged checkpoint"
if cmp -s "$tmp/straight/checkpoints/$final" "$run/checkpoints/$final"; then
  echo "ok: after $rounds kills the final $final equals the uninterrupted run's"
else
  fail "the final $final differs from the uninterrupted run's"
fi
# log.jsonl reads as one run: each logged iteration once, in order.
its="$(grep -o '"iteration":[0-9]*' "$run/log.jsonl" | cut -d: -f2)"
[ "$its" = "$(sort -n -u <<<"$its")" ] || fail "log.jsonl repeats or reorders iterations after the resumes"

# A run killed before its first checkpoint (config.json only): --resume starts it over, with a notice.
mkdir -p "$tmp/early" && cp "$tmp/straight/config.json" "$tmp/early/"
train -o "$tmp/early" --resume >"$tmp/early.log" 2>&1 || { cat "$tmp/early.log"; fail "resume without checkpoint"; }
grep -q "no checkpoint written yet; starting the run from the beginning" "$tmp/early.log" || fail "no notice: $(head -3 "$tmp/early.log")"
cmp -s "$tmp/straight/checkpoints/$final" "$tmp/early/checkpoints/$final" || fail "the restarted run differs from the uninterrupted one"

# A damaged latest checkpoint: the resume warns, names it, falls back, and still ends identical.
cp -r "$tmp/straight" "$tmp/damaged"
rm "$tmp/damaged/checkpoints/$final"* "$tmp/damaged/checkpoints/latest"
newest="$(ls "$tmp/damaged/checkpoints" | grep -E '^ckpt_[0-9]+\.pt$' | sort | tail -1)"
echo "$newest" >"$tmp/damaged/checkpoints/latest"
size=$(stat -c %s "$tmp/damaged/checkpoints/$newest")
byte=$(od -An -tu1 -j $((size / 2)) -N1 "$tmp/damaged/checkpoints/$newest" | tr -d ' ')
printf "\\$(printf '%03o' $((255 - byte)))" | dd of="$tmp/damaged/checkpoints/$newest" bs=1 seek=$((size / 2)) conv=notrunc status=none
train -o "$tmp/damaged" --resume >"$tmp/damaged.log" 2>&1 || { cat "$tmp/damaged.log"; fail "resume after damage"; }
grep -q "$newest: skipped, contents differ" "$tmp/damaged.log" || fail "no warning naming the damaged $newest: $(head -5 "$tmp/damaged.log")"
cmp -s "$tmp/straight/checkpoints/$final" "$tmp/damaged/checkpoints/$final" ||
  fail "the run resumed past a damaged checkpoint differs from the uninterrupted one"

# A full disk (a file-size limit below a checkpoint's size): a clear error naming the checkpoint,
# exit != 0, the previous checkpoint intact and still the latest; without the limit the run ends
# identical.
train -o "$tmp/full" --max-steps 100 >"$tmp/full0.log" 2>&1 || { cat "$tmp/full0.log"; fail "run before the full disk"; }
kept="$(cat "$tmp/full/checkpoints/latest")"
limit_kb=$(($(stat -c %s "$tmp/full/checkpoints/$kept") / 2048))
(ulimit -f "$limit_kb"; exec "$bin" train "$tmp/scene" "${opts[@]}" -o "$tmp/full" --resume) >"$tmp/full1.log" 2>&1
rc=$?
[ $rc -ne 0 ] || fail "a checkpoint write over the file-size limit exited 0"
grep -q "error: .*ckpt_[0-9]*\.pt\.tmp: write error (disk full" "$tmp/full1.log" ||
  fail "no clear error on a full disk: $(tail -2 "$tmp/full1.log")"
[ "$(cat "$tmp/full/checkpoints/latest")" = "$kept" ] || fail "latest moved after the failed write"
ls "$tmp/full/checkpoints" | grep -q '\.tmp$' && fail "a partial checkpoint was left behind"
train -o "$tmp/full" --resume >"$tmp/full2.log" 2>&1 || { cat "$tmp/full2.log"; fail "resume after the full disk"; }
grep -q "resumed from $tmp/full/checkpoints/$kept at" "$tmp/full2.log" || fail "did not resume from $kept after the full disk"
cmp -s "$tmp/straight/checkpoints/$final" "$tmp/full/checkpoints/$final" || fail "the run after the full disk differs"
echo "full disk: exit $rc, $(grep -o 'error: .*' "$tmp/full1.log" | head -1)"

[ $failures -eq 0 ] && echo "all kill/resume checks passed" || echo "$failures failures"
exit $((failures > 0))
