// tests/output/test_real_data.cpp — the writers on the release demo's real inputs (../shared/data/
// stacom_test01: the box001 mesh, 3181 vertices, not watertight, and its 156-frame captured trajectory whose
// rotations are up to 0.017 from orthonormal): scene.glb validates with zero errors and loads back through
// tinygltf (engine/geometry's loader), preview.png shows the object in every panel. Skips without the data.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "engine/geometry/mesh.h"
#include "engine/output/gltf_scene.h"
#include "engine/output/palette.h"
#include "engine/output/png.h"
#include "engine/output/preview.h"
#include "tests/output/gltf_validator.h"
#include "tests/output/synthetic_scene.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;

namespace {

// The synthetic people walking beside the real object: their root follows the object's x/z.
output::SceneInput real_object_scene(const geometry::TriMesh& mesh, const std::vector<float>& poses, int64_t frames) {
  auto scene = test::make_synthetic_scene(frames).scene;
  scene.object.name = "box001";
  scene.object.vertices.clear();
  scene.object.triangles.clear();
  for (const auto& v : mesh.vertices)
    for (int c = 0; c < 3; ++c) scene.object.vertices.push_back(float(v[c]));
  for (const auto& f : mesh.faces)
    for (int c = 0; c < 3; ++c) scene.object.triangles.push_back(uint32_t(f[size_t(c)]));
  scene.object.poses = poses;
  for (auto& body : scene.people)
    for (int64_t t = 0; t < frames; ++t) {
      body.root_translation[size_t(t) * 3 + 0] = poses[size_t(t) * 16 + 3];
      body.root_translation[size_t(t) * 3 + 2] = poses[size_t(t) * 16 + 11];
    }
  return scene;
}

}  // namespace

TEST_CASE("real demo object and trajectory: scene.glb has zero validator errors and loads through tinygltf") {
  const auto obj = test::shared_data("stacom_test01/box001.obj");
  const auto traj = test::shared_data("stacom_test01/trajectory.npy");
  if (!obj || !traj) return;
  const auto loaded = geometry::load_obj(*obj);
  const wf::NpyArray trajectory = wf::read_npy(*traj);
  REQUIRE(trajectory.shape == std::vector<int64_t>{156, 4, 4});
  const auto scene = real_object_scene(loaded.mesh, trajectory.to_float32(), 156);

  const std::string dir = test::temp_dir("real_scene");
  const std::string path = dir + "/scene.glb";
  output::write_scene_glb(path, scene);
  const auto run = test::run_gltf_validator(path);
  if (run.ran) {
    test::print_validator_issues("box001 + trajectory.npy (156 frames)", run.report);
    CHECK(run.report["issues"]["numErrors"].get<int>() == 0);
  }

  // tinygltf (through engine/geometry) reads the same file: every mesh's triangles, in the rest pose.
  const auto back = geometry::load_gltf(path);
  size_t expected_vertices = scene.object.vertices.size() / 3, expected_faces = scene.object.triangles.size() / 3;
  for (const auto& body : scene.people) {
    expected_vertices += body.rest_vertices.size() / 3;
    expected_faces += body.triangles.size() / 3;
  }
  CHECK(back.mesh.vertices.size() == expected_vertices);
  CHECK(back.mesh.faces.size() <= expected_faces);  // the loader drops zero-area faces, with a warning
  CHECK(back.mesh.faces.size() >= expected_faces - 10);
}

TEST_CASE("real demo object and trajectory: preview.png shows the object in each of the six panels") {
  const auto obj = test::shared_data("stacom_test01/box001.obj");
  const auto traj = test::shared_data("stacom_test01/trajectory.npy");
  if (!obj || !traj) return;
  const auto loaded = geometry::load_obj(*obj);
  const auto poses = wf::read_npy(*traj).to_float32();
  const auto scene = real_object_scene(loaded.mesh, poses, 156);
  std::vector<output::PreviewPanel> panels;
  for (int64_t t : output::preview_key_frames(156)) {
    output::PreviewPanel panel;
    panel.frame = t;
    for (size_t p = 0; p < scene.people.size(); ++p)
      panel.meshes.push_back(
          {test::skin_body(scene.people[p], t), scene.people[p].triangles, output::person_colour(int(p))});
    panel.meshes.push_back(
        {test::object_world_vertices(scene.object, t), scene.object.triangles, output::kObjectColour});
    panels.push_back(std::move(panel));
  }
  const auto sheet = output::render_contact_sheet(panels);
  const std::string dir = test::temp_dir("real_preview");
  output::write_png(dir + "/preview.png", sheet);
  const output::PreviewOptions options;
  for (int i = 0; i < 6; ++i) {
    int green = 0;
    const int x0 = (i % 3) * options.panel_width, y0 = (i / 3) * options.panel_height;
    for (int y = y0; y < y0 + options.panel_height; ++y)
      for (int x = x0; x < x0 + options.panel_width; ++x) {
        const uint8_t* p = sheet.pixel(x, y);
        green += p[1] > p[0] + 30 && p[1] > p[2] + 30;
      }
    INFO("panel " << i);
    CHECK(green >= 100);
  }
}
