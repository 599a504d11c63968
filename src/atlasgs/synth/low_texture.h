// `--texture low`: plain walls and ceilings as painted plaster (0.5 % variation at ~25 cm, 0.3 % at
// ~1 cm instead of 2 % and 1 %), floors, furniture and facades unchanged, and, in a room, 3-4 posters:
// textured rectangles on walls, kept as texture regions of the wall's material (Material::posters),
// so the geometry, labels (wall) and GT are exactly those of the default scene.
#pragma once

#include <cstdint>

#include "atlasgs/synth/geometry.h"

namespace atlasgs {

// Paint noise amplitudes of `--texture low`.
inline constexpr double kLowPaintCoarse = 0.005, kLowPaintFine = 0.003, kLowPaintFineFreq = 100;

// Applies `--texture low` to a scene built by BuildScene. Posters are placed on walls where no solid
// stands within 5 cm in front of them; their draws come from `seed`, apart from the scene's own.
void ApplyLowTexture(SynthScene* scene, uint64_t seed);

}  // namespace atlasgs
