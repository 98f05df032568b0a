// engine/stability/object_body.h — the carried object as the stability stage's physics body: its convex hull
// (collision shape) and its mass properties from the mesh (engine/geometry/mass_properties: the mesh when it is
// watertight, else its hull), at a given mass (the release's 5 kg) or a density.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "engine/geometry/mesh.h"

namespace stacom::stability {

inline constexpr double kDefaultObjectMass = 5.0;  // kg, the release's

struct ObjectBody {
  std::vector<Eigen::Vector3d> hull_vertices;      // object frame, m
  std::vector<std::array<int, 3>> hull_triangles;  // outward
  std::vector<Eigen::Vector3d> mesh_vertices;      // the mesh itself (for trimesh collision), object frame
  std::vector<std::array<int, 3>> mesh_triangles;
  double mass = 0;  // kg
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the centre of mass, object axes
  std::vector<std::string> warnings;                  // e.g. "not watertight: mass properties of its convex hull"
};

// mass > 0: that mass (the inertia scaled to it, uniform density); otherwise density (kg/m³) × volume.
// Throws std::invalid_argument for a mesh that spans no volume.
ObjectBody object_body(const geometry::TriMesh& mesh, double mass = kDefaultObjectMass, double density = 0);

}  // namespace stacom::stability
