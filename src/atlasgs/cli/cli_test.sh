#!/usr/bin/env bash
# End-to-end checks of the `atlasgs` executable: bad input gives one clear error line naming the
# problem and a non-zero exit; the happy path of synth + info works. Usage: cli_test.sh <atlasgs>
set -u
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0

# expect_error <pattern> <command...>: the command must exit non-zero and print <pattern> on stderr.
expect_error() {
  local pattern="$1"; shift
  local err rc
  err="$("$@" 2>&1 >/dev/null)"; rc=$?
  if [ $rc -eq 0 ]; then echo "FAIL (exit 0): $*"; failures=$((failures + 1)); return; fi
  if ! grep -q -- "$pattern" <<<"$err"; then
    echo "FAIL (message): $* -> '$err' lacks '$pattern'"; failures=$((failures + 1)); return
  fi
  echo "ok: $* -> exit $rc: $err"
}

"$bin" synth "$tmp/scene" --scene room --views 3 --width 48 --height 36 >/dev/null 2>&1 || { echo "FAIL: synth"; exit 1; }
json="$("$bin" info "$tmp/scene" --json)" || { echo "FAIL: info"; exit 1; }
grep -q '"frames": 3' <<<"$json" || { echo "FAIL: info --json lacks frames 3"; failures=$((failures + 1)); }
grep -q '"layout": "atlasgs"' <<<"$json" || { echo "FAIL: info --json lacks layout"; failures=$((failures + 1)); }

# eval: per-class metrics from the scene's own labels, found automatically for its gt/mesh.ply; an
# explicit label file of another length is an error naming it and both counts.
out="$("$bin" eval --mesh "$tmp/scene/gt/mesh.ply" --gt "$tmp/scene/gt/mesh.ply" --scene "$tmp/scene" --samples 5000 \
  -o "$tmp/metrics.json" 2>&1)" || { echo "FAIL: eval with labels: $out"; failures=$((failures + 1)); }
grep -q "mesh_labels.npy (the scene's, found automatically)" <<<"$out" || { echo "FAIL: eval auto labels: $out"; failures=$((failures + 1)); }
grep -q "^  floor  " <<<"$out" || { echo "FAIL: eval per-class table: $out"; failures=$((failures + 1)); }
grep -q '"per_class"' "$tmp/metrics.json" || { echo "FAIL: metrics.json lacks per_class"; failures=$((failures + 1)); }
out="$("$bin" eval --mesh "$tmp/scene/gt/mesh.ply" --gt "$tmp/scene/gt/mesh.ply" --samples 5000 -o "$tmp/m2.json" 2>&1)"
grep -q "per class" <<<"$out" && { echo "FAIL: per class without labels: $out"; failures=$((failures + 1)); }
hdr="{'descr': '|u1', 'fortran_order': False, 'shape': (2,), }"
{ printf '\x93NUMPY\x01\x00\x76\x00%-117s\n' "$hdr"; printf '\x00\x01'; } > "$tmp/two_labels.npy"
faces="$(grep -a "element face" "$tmp/scene/gt/mesh.ply" | awk '{print $3}')"
expect_error "$tmp/two_labels.npy: 2 labels, but the GT mesh $tmp/scene/gt/mesh.ply has $faces faces" \
  "$bin" eval --mesh "$tmp/scene/gt/mesh.ply" --gt "$tmp/scene/gt/mesh.ply" --labels "$tmp/two_labels.npy" -o "$tmp/m3.json"
expect_error "$tmp/nope.npy: label file not found" \
  "$bin" eval --mesh "$tmp/scene/gt/mesh.ply" --gt "$tmp/scene/gt/mesh.ply" --labels "$tmp/nope.npy" -o "$tmp/m3.json"

expect_error "dataset folder not found" "$bin" info "$tmp/nope"
expect_error "$tmp/nope: scene folder not found" "$bin" bench train "$tmp/nope" --preset test
expect_error "$tmp/nope.pt: checkpoint or run folder not found" "$bin" bench train --from-checkpoint "$tmp/nope.pt"
expect_error "raise --set iterations=N" "$bin" bench train "$tmp/scene" --preset test --warmup 100 --iterations 100
out="$("$bin" bench train "$tmp/scene" --preset test --warmup 1 --iterations 3 --threads 1 --json 2>/dev/null)" ||
  { echo "FAIL: bench train: $out"; failures=$((failures + 1)); }
grep -q '"raster_backward"' <<<"$out" || { echo "FAIL: bench train --json lacks raster_backward: $out"; failures=$((failures + 1)); }
expect_error "unrecognised dataset layout" "$bin" info "$tmp"

cp -r "$tmp/scene" "$tmp/opencv"
rm "$tmp/opencv/sparse/cameras.bin"
awk '/^#/ {print; next} {print $1, "OPENCV", $3, $4, $5, $6, $7, $8, 0.01, 0, 0, 0}' "$tmp/scene/sparse/cameras.txt" \
  > "$tmp/opencv/sparse/cameras.txt"
expect_error "OPENCV" "$bin" info "$tmp/opencv"

cp -r "$tmp/scene" "$tmp/missing"
rm "$tmp/missing/images/000001.png"
expect_error "000001.png" "$bin" info "$tmp/missing"

cp -r "$tmp/scene" "$tmp/truncated"
head -c 100 "$tmp/scene/sparse/images.bin" > "$tmp/truncated/sparse/images.bin"
expect_error "truncated" "$bin" info "$tmp/truncated"

# priors import: bad input is named.
expect_error "give --depth, --normal and/or --semantic" "$bin" priors import "$tmp/scene"
expect_error "--semantic needs --label-map" "$bin" priors import "$tmp/scene" --semantic "$tmp/scene/semantics"
expect_error "--label-map is for label images" "$bin" priors import "$tmp/scene" --semantic "$tmp/scene/semantics" \
  --semantic-format coco-panoptic --label-map "$tmp/scene/gt/scene.json"
expect_error "semantics/000000.npz: exists (pass --overwrite" "$bin" priors labels "$tmp/scene"
expect_error "unknown COCO category ids 'detectron'" "$bin" priors import "$tmp/scene" --semantic "$tmp/scene/semantics" \
  --semantic-format coco-panoptic --coco-ids detectron
expect_error "$tmp/nope: folder not found" "$bin" priors import "$tmp/scene" --depth "$tmp/nope"
expect_error "unknown normal convention 'dsine'" "$bin" priors import "$tmp/scene" --normal "$tmp/scene/normals" --normal-convention dsine
expect_error "depths/000000.npy: exists" "$bin" priors import "$tmp/scene" --depth "$tmp/scene/depths"

# sfm: a scene from photos, and pose comparison.
expect_error "give a photo folder and the scene to write" "$bin" sfm
expect_error "$tmp/nope: photo folder not found" "$bin" sfm "$tmp/nope" -o "$tmp/sfm_scene"
expect_error "mapper registered 0 of 3 photos" "$bin" sfm "$tmp/scene/images" -o "$tmp/sfm_scene"
expect_error "unknown camera model 'FISHEYE'" "$bin" sfm "$tmp/scene/images" -o "$tmp/sfm_scene2" --camera FISHEYE
expect_error "already holds a scene" "$bin" sfm "$tmp/scene/images" -o "$tmp/scene"
expect_error "$tmp/nope: not found" "$bin" sfm compare "$tmp/nope" --reference "$tmp/scene"
out="$("$bin" sfm compare "$tmp/scene" --reference "$tmp/scene")" || { echo "FAIL: sfm compare"; failures=$((failures + 1)); }
grep -q "3 images in both" <<<"$out" || { echo "FAIL: sfm compare output: $out"; failures=$((failures + 1)); }

expect_error "unknown option 'loss.lamda_depth'" "$bin" train "$tmp/scene" -o "$tmp/run" --preset test --set loss.lamda_depth=1
expect_error "unknown preset" "$bin" train "$tmp/scene" -o "$tmp/run2" --preset slow

# Outputs of a run: export-splats, report, ablate.
expect_error "$tmp/nope_run/config.json" "$bin" export-splats "$tmp/nope_run" -o "$tmp/s.ply"
expect_error "$tmp/nope_run/config.json" "$bin" report "$tmp/nope_run"
expect_error "$tmp/nope_scene: scene folder not found" "$bin" ablate "$tmp/nope_scene" -o "$tmp/abl"
expect_error "$tmp/none.sens: .sens file not found" "$bin" import scannet "$tmp/none.sens" -o "$tmp/imp"
expect_error "$tmp/scene/dslr: not found" "$bin" import scannetpp "$tmp/scene" -o "$tmp/imp"
expect_error "unknown ablation row 'bogus'" "$bin" ablate "$tmp/scene" -o "$tmp/abl" --rows full,bogus
expect_error "unknown option 'nope.key'" "$bin" ablate "$tmp/scene" -o "$tmp/abl" --preset test --set nope.key=1
"$bin" train "$tmp/scene" -o "$tmp/tiny" --preset test --set iterations=20 --set checkpoints=[1.0] >/dev/null 2>&1 \
  || { echo "FAIL: tiny train"; failures=$((failures + 1)); }
expect_error "$tmp/tiny/mesh.ply: mesh not found" "$bin" report "$tmp/tiny" --mesh "$tmp/tiny/mesh.ply"
expect_error "mesh: --voxel must be >= 0" "$bin" mesh "$tmp/tiny" -o "$tmp/tiny/m.ply" --voxel -1
# The default TSDF voxel is the run's anchor voxel (0.05 m in the test preset).
out="$("$bin" mesh "$tmp/tiny" -o "$tmp/tiny/m.ply" 2>&1)"
echo "$out" | grep -q "views, voxel 0.05 m, truncation 0.25 m" || { echo "FAIL: mesh default voxel: $out"; failures=$((failures + 1)); }
rm -f "$tmp/tiny/m.ply"
# structure-stats: the rendered / GT depth ratio per GT class, in the JSON (stdout) and as a table (stderr).
out="$("$bin" structure-stats "$tmp/tiny" 2>"$tmp/stats_err.txt")" || { echo "FAIL: structure-stats: $out"; failures=$((failures + 1)); }
grep -q '"ratio_by_class"' <<<"$out" || { echo "FAIL: structure-stats JSON lacks ratio_by_class"; failures=$((failures + 1)); }
grep -q "rendered / GT depth per GT class (3 train views)" "$tmp/stats_err.txt" \
  || { echo "FAIL: structure-stats table: $(cat "$tmp/stats_err.txt")"; failures=$((failures + 1)); }
out="$("$bin" export-splats "$tmp/tiny" -o "$tmp/tiny/splats.ply" 2>&1)" || { echo "FAIL: export-splats: $out"; failures=$((failures + 1)); }
head -c 200 "$tmp/tiny/splats.ply" 2>/dev/null | grep -q "property float f_dc_0" || { echo "FAIL: splats.ply header"; failures=$((failures + 1)); }
out="$("$bin" report "$tmp/tiny" 2>&1)" || { echo "FAIL: report: $out"; failures=$((failures + 1)); }
grep -q "<section id=\"curves\">" "$tmp/tiny/report.html" 2>/dev/null || { echo "FAIL: report.html lacks curves"; failures=$((failures + 1)); }

if [ $failures -ne 0 ]; then echo "$failures check(s) failed"; exit 1; fi
echo "all CLI checks passed"
