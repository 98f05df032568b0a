// engine/synth/objects.h — the procedural objects two people carry: boxes, crates, long boxes (planks), low
// tables and cylinders (barrels, tubes) of 0.2 to 2.0 m, or a given mesh; their mass from size and density.
// Train and test splits are split by object: an object's split is a pure function of its index.
#pragma once

#include <cstdint>
#include <string>

#include "engine/geometry/mesh.h"

namespace stacom::synth {

enum class ObjectKind { Box, Crate, Plank, LowTable, Cylinder, Mesh };
inline constexpr int kProceduralKinds = 5;  // Box .. Cylinder
const char* kind_name(ObjectKind kind);

struct SynthObject {
  std::string id;  // e.g. "box-000017": kind and catalogue index
  ObjectKind kind = ObjectKind::Box;
  geometry::TriMesh mesh;        // object frame: centred on its bounding box, Y up, metres
  geometry::Vec3 extent;         // bounding box size (x, y, z), m
  double density = 0;            // kg/m³ (of the solid the mesh bounds)
  double mass = 0;               // kg
  bool carried_at_ends = false;  // long objects: the two people hold its two ends and walk forward
};

enum class Split { Train, Test };
const char* split_name(Split split);
// One object in five is held out for testing, chosen by a hash of the index (not by kind).
Split split_of(int64_t object_index);

// Catalogue entry `index` (any 64-bit index): its kind cycles through the five kinds and its size, proportions
// and density are drawn from the kind's ranges by a generator seeded with (seed, index). Same (seed, index),
// same object, bit for bit.
SynthObject catalogue_object(uint64_t seed, int64_t index);
// A given mesh as an object: recentred on its bounding box; mass from `density` and its volume (its convex hull
// when it is not closed). Throws std::invalid_argument when it has no extent.
SynthObject mesh_object(const geometry::TriMesh& mesh, const std::string& name, double density = 300.0);

}  // namespace stacom::synth
