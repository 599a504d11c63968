// libFuzzer harness: a COCO-panoptic `segments_info` JSON (scene/coco_panoptic.h), as
// `atlasgs priors import --semantic-format coco-panoptic` reads it beside each segment-id PNG, under
// both category numberings and both class mappings.
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/scene/coco_panoptic.h"
#include "atlasgs/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = atlasgs::fuzz::ScratchDir() / "segments_info.json";
  atlasgs::fuzz::WriteBytes(path, data, size);
  for (const auto ids : {atlasgs::CocoCategoryIds::kContiguous, atlasgs::CocoCategoryIds::kCoco})
    for (const auto mapping : {atlasgs::CocoMapping::kIndoor, atlasgs::CocoMapping::kOutdoor}) {
      try {
        (void)atlasgs::ReadPanopticSegments(path, ids, mapping);
      } catch (const atlasgs::Error&) {
      }
    }
  return 0;
}
