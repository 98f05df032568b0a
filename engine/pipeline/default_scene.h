// engine/pipeline/default_scene.h — the embedded default input of `stacom generate` (made in code, nothing to
// download): a box and a lift-and-carry trajectory.
#pragma once

#include <cstdint>

#include "engine/geometry/mesh.h"
#include "kernels/tensor.h"

namespace stacom::pipeline {

// The default box: 0.60 m (x) × 0.35 m (y, up) × 0.45 m (z), centred on its object-frame origin, every face
// split into 4 × 4 quads (192 triangles, counter-clockwise seen from outside, watertight).
struct BoxSize {
  double x = 0.60, y = 0.35, z = 0.45;
};
geometry::TriMesh make_box_mesh(const BoxSize& size = {}, int divisions = 4);

// The default trajectory for that box, (frames, 4, 4) world-from-object at 30 fps, Y up:
//   frames [0, 24)   the box rests on the floor (its centre at half its height, x = z = 0);
//   frames [24, 48)  it is lifted to a centre height of 0.90 m (smoothstep in time);
//   frames [48, T)   it is carried 1.6 m along +x while turning 15° about +Y (smoothstep in time).
// frames ≥ 49; the default is the networks' 128-frame window.
Tensor lift_and_carry_trajectory(const BoxSize& size = {}, int64_t frames = 128);

}  // namespace stacom::pipeline
