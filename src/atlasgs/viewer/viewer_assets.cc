#include "atlasgs/viewer/viewer_assets.h"

extern "C" {
extern const char atlasgs_viewer_bundle_begin[], atlasgs_viewer_bundle_end[];
extern const char atlasgs_viewer_html_begin[], atlasgs_viewer_html_end[];
}

namespace atlasgs {

std::string_view ViewerBundleScript() {
  return {atlasgs_viewer_bundle_begin, size_t(atlasgs_viewer_bundle_end - atlasgs_viewer_bundle_begin)};
}

std::string_view ViewerHtmlTemplate() {
  return {atlasgs_viewer_html_begin, size_t(atlasgs_viewer_html_end - atlasgs_viewer_html_begin)};
}

}  // namespace atlasgs
