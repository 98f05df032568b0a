// engine/synth/objects.cpp — procedural objects (see objects.h). Size ranges are the longest side in metres;
// densities are of the solid the mesh bounds (a crate or barrel is mostly air: its density is low).
#include "engine/synth/objects.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/geometry/mass_properties.h"
#include "engine/geometry/primitives.h"
#include "engine/random.h"

namespace stacom::synth {

namespace {

using geometry::Vec3;

constexpr double kMaxProceduralMass = 60.0;  // kg: what two adults carry at waist height without strain

// splitmix64: a well-mixed hash of the object index for the split.
uint64_t mix(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void finish(SynthObject& o) {
  const geometry::Aabb b = geometry::bounding_box(o.mesh.vertices);
  const Vec3 centre = 0.5 * (b.lo + b.hi);
  for (Vec3& v : o.mesh.vertices) v = v - centre;
  o.extent = b.hi - b.lo;
  std::vector<std::string> warnings;
  o.mass = geometry::object_mass_properties(o.mesh, o.density, warnings, o.id).mass;
  if (o.kind != ObjectKind::Mesh && o.mass > kMaxProceduralMass) {  // two people carry it: lighten the material
    o.density *= kMaxProceduralMass / o.mass;
    o.mass = kMaxProceduralMass;
  }
  const double longest = std::max(o.extent.x, o.extent.z), shortest = std::min(o.extent.x, o.extent.z);
  o.carried_at_ends = longest > 1.2 && longest > 2.5 * shortest;
}

}  // namespace

const char* kind_name(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::Box:
      return "box";
    case ObjectKind::Crate:
      return "crate";
    case ObjectKind::Plank:
      return "plank";
    case ObjectKind::LowTable:
      return "table";
    case ObjectKind::Cylinder:
      return "cylinder";
    case ObjectKind::Mesh:
      return "mesh";
  }
  return "?";
}

const char* split_name(Split split) { return split == Split::Train ? "train" : "test"; }

Split split_of(int64_t object_index) { return mix(uint64_t(object_index)) % 5 == 0 ? Split::Test : Split::Train; }

// The lowest top of a catalogue object resting on the floor, m: the generator's people cannot get their hands
// lower than about 0.3 m within their joint limits (a deep stoop is not built), so flatter boxes and planks,
// and barrels too narrow for two people's hands, are not drawn.
constexpr double kLowestTop = 0.3;
// The front person of a long object holds it behind their back and lifts it from the floor in a squat with the
// back upright, which reaches less low.
constexpr double kLowestLongTop = 0.45;

SynthObject catalogue_object(uint64_t seed, int64_t index) {
  Rng rng(seed ^ 0x6F626A656374ull, uint64_t(index));  // "object"
  SynthObject o;
  o.kind = ObjectKind(((index % kProceduralKinds) + kProceduralKinds) % kProceduralKinds);
  char id[48];
  std::snprintf(id, sizeof id, "%s-%06lld", kind_name(o.kind), static_cast<long long>(index));
  o.id = id;
  switch (o.kind) {
    case ObjectKind::Box: {  // cardboard or wooden boxes, 0.3-0.9 m
      const double x = rng.uniform(0.3, 0.9);
      o.mesh = geometry::box_mesh({x, std::max(kLowestTop, x * rng.uniform(0.4, 0.9)), x * rng.uniform(0.5, 1.0)});
      o.density = rng.uniform(60, 250);
      break;
    }
    case ObjectKind::Crate: {  // crates: squat, heavier, 0.4-1.0 m
      const double x = rng.uniform(0.4, 1.0);
      o.mesh = geometry::box_mesh({x, std::max(kLowestTop, x * rng.uniform(0.35, 0.6)), x * rng.uniform(0.6, 0.9)});
      o.density = rng.uniform(80, 200);
      break;
    }
    case ObjectKind::Plank: {  // long boxes and beams (packaged furniture, timber), 1.4-2.0 m long
      const double x = rng.uniform(1.4, 2.0);
      o.mesh = geometry::box_mesh({x, rng.uniform(kLowestLongTop, 0.6), rng.uniform(0.2, 0.45)}, 6);
      o.density = rng.uniform(120, 450);
      break;
    }
    case ObjectKind::LowTable: {  // coffee tables and benches, 0.6-1.6 m
      const double x = rng.uniform(0.6, 1.6), y = rng.uniform(0.35, 0.55);
      o.mesh =
          geometry::table_mesh({x, y, x * rng.uniform(0.45, 0.8)}, rng.uniform(0.03, 0.06), rng.uniform(0.04, 0.07));
      o.density = rng.uniform(400, 700);
      break;
    }
    case ObjectKind::Cylinder: {  // upright barrels and drums, 0.4-1.1 m
      const double radius = rng.uniform(0.2, 0.32);
      o.mesh = geometry::cylinder_mesh(radius, rng.uniform(std::max(0.45, 1.5 * radius), 1.1));
      o.density = rng.uniform(60, 220);
      break;
    }
    case ObjectKind::Mesh:
      break;
  }
  finish(o);
  return o;
}

SynthObject mesh_object(const geometry::TriMesh& mesh, const std::string& name, double density) {
  if (mesh.vertices.empty() || mesh.faces.empty()) throw std::invalid_argument(name + ": the mesh has no triangles");
  SynthObject o;
  o.id = name;
  o.kind = ObjectKind::Mesh;
  o.mesh = mesh;
  o.density = density;
  const geometry::Aabb b = geometry::bounding_box(mesh.vertices);
  const Vec3 e = b.hi - b.lo;
  if (!(std::min({e.x, e.y, e.z}) > 0)) throw std::invalid_argument(name + ": the mesh is flat (no volume)");
  finish(o);
  return o;
}

}  // namespace stacom::synth
