// The viewer page's static files, built into the binary (viewer_assets.S.in): the page script
// (web/main.js bundled with three.js and Spark by esbuild; their licence comments at its end) and
// the page's HTML template (web/index.html, "@TITLE@" replaced by the writer).
#pragma once

#include <string_view>

namespace atlasgs {

std::string_view ViewerBundleScript();
std::string_view ViewerHtmlTemplate();

}  // namespace atlasgs
