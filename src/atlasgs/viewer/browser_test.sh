#!/bin/bash
# viewer.BrowserShowsMeshAndSplats: `atlasgs view` on a short run of a small synth room, loaded from a
# file:// URL in headless Chromium (WebGL through SwiftShader) by web/browser_test.mjs, which waits for
# the page's ready signal, screenshots the mesh (RGB and error colours) and the splats, and checks that
# each covers a sensible part of the canvas. Screenshots: $ATLASGS_VIEWER_SHOTS (default: the test folder).
set -euo pipefail
bin="$1"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tmp="$(mktemp -d /tmp/atlasgs_viewer_test.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
shots="${ATLASGS_VIEWER_SHOTS:-$tmp/shots}"
"$bin" synth "$tmp/scene" --scene room --views 12 --width 96 --height 72 >/dev/null
"$bin" train "$tmp/scene" -o "$tmp/run" --preset test --set iterations=60 --set checkpoints=[1.0] --set eval=true \
  --set num_threads=1 >/dev/null 2>&1
"$bin" mesh "$tmp/run" -o "$tmp/run/mesh.ply" --voxel 0.03 >/dev/null
"$bin" view "$tmp/run" -o "$tmp/viewer"
node "$here/web/browser_test.mjs" "$tmp/viewer" "$shots" --min-cover 0.05 --max-cover 0.9
