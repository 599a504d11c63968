// Camera trajectories of the synthetic scenes.
// Room: one loop inside the room, cameras 45 % of the way from the centroid to the walls, each
// looking across the room (so every wall is seen from inside), pitch oscillating in [-28, +17] deg with
// a 6-view period (so floor and ceiling are seen at any view count >= 6), small roll.
// Street: a loop around the plaza centre looking outwards at the facades; every third view is
// elevated (10-14 m, looking down ~22 deg), the others at street level (1.7 m, looking up ~10 deg).
// Room, --trajectory handheld: a person walking one loop round the room and panning as real scans
// do. The distance from the centre wanders between 35 and 75 % of the way to the walls (never
// within 0.8 m of a wall or 0.35 m of furniture); the view swings smoothly between looking across
// the room and facing the nearest wall from 1-2 m (4 swings per loop), pans a little, and its pitch
// swings between looking down at the floor (-40 deg) and up at the ceiling (+55 deg at the top of a
// few bursts). Many views then see mostly plain wall or ceiling, which SfM leaves without points.
// Phases are drawn from the seed.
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
