// Camera trajectories of the synthetic scenes.
// Room: one loop inside the room, cameras 45 % of the way from the centroid to the walls, each
// looking across the room (so every wall is seen from inside), pitch oscillating in [-28, +17] deg with
// a 6-view period (so floor and ceiling are seen at any view count >= 6), small roll.
// Street: a loop around the plaza centre looking outwards at the facades; every third view is
// elevated (10-14 m, looking down ~22 deg), the others at street level (1.7 m, looking up ~10 deg).
#pragma once

#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/options.h"

namespace atlasgs {

// Pinhole, square pixels, principal point at the image centre (COLMAP convention: W/2, H/2).
Intrinsics SynthIntrinsics(const SynthOptions& options);
// World-frame cameras (the scene's world_from_local already applied).
std::vector<Camera> SynthTrajectory(const SynthScene& scene, const SynthOptions& options);

}  // namespace atlasgs
