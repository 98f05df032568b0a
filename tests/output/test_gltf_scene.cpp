// tests/output/test_gltf_scene.cpp — scene.glb: skinning helpers, the container and accessors read back,
// the exported animation re-evaluated with glTF's own semantics against an independent FK/LBS, Khronos'
// validator reporting zero errors, and bad inputs rejected without leaving a file.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>

#include "engine/output/gltf_scene.h"
#include "engine/output/palette.h"
#include "tests/output/glb_reader.h"
#include "tests/output/gltf_validator.h"
#include "tests/output/synthetic_scene.h"
#include "tests/test_support.h"

using namespace stacom;
using nlohmann::json;

namespace {

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Rodrigues' formula, written out, for the quaternion helpers' checks. R: (3, 3) row-major.
std::array<float, 9> rodrigues(const double aa[3]) {
  const double angle = std::sqrt(aa[0] * aa[0] + aa[1] * aa[1] + aa[2] * aa[2]);
  const double k[3] = {aa[0] / angle, aa[1] / angle, aa[2] / angle};
  const double c = std::cos(angle), s = std::sin(angle), C = 1 - c;
  return {float(c + k[0] * k[0] * C),        float(k[0] * k[1] * C - k[2] * s), float(k[0] * k[2] * C + k[1] * s),
          float(k[1] * k[0] * C + k[2] * s), float(c + k[1] * k[1] * C),        float(k[1] * k[2] * C - k[0] * s),
          float(k[2] * k[0] * C - k[1] * s), float(k[2] * k[1] * C + k[0] * s), float(c + k[2] * k[2] * C)};
}

// Column-major 4×4 products and TRS, as glTF states node transforms.
using Mat4 = std::array<double, 16>;
Mat4 mat_mul(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr)
      for (int k = 0; k < 4; ++k) r[c * 4 + rr] += a[k * 4 + rr] * b[c * 4 + k];
  return r;
}
Mat4 trs(const double t[3], const double q[4]) {
  const float qf[4] = {float(q[0]), float(q[1]), float(q[2]), float(q[3])};
  const auto r = test::matrix_from_quaternion(qf);  // row-major
  Mat4 m{};
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) m[col * 4 + row] = r[row * 3 + col];
  m[12] = t[0];
  m[13] = t[1];
  m[14] = t[2];
  m[15] = 1;
  return m;
}

struct Evaluated {
  std::vector<Mat4> global;  // per node, world transform at the evaluated frame
};

// Node world transforms at key frame k, taking animated TRS values from the file's samplers.
Evaluated evaluate_nodes(const test::Glb& glb, int64_t k) {
  const auto& nodes = glb.json["nodes"];
  const size_t n = nodes.size();
  std::vector<std::array<double, 3>> translation(n, {0, 0, 0});
  std::vector<std::array<double, 4>> rotation(n, {0, 0, 0, 1});
  for (size_t i = 0; i < n; ++i) {
    if (nodes[i].contains("translation"))
      for (int c = 0; c < 3; ++c) translation[i][c] = nodes[i]["translation"][c].get<double>();
    if (nodes[i].contains("rotation"))
      for (int c = 0; c < 4; ++c) rotation[i][c] = nodes[i]["rotation"][c].get<double>();
  }
  const auto& anim = glb.json["animations"][0];
  for (const auto& ch : anim["channels"]) {
    const auto& sampler = anim["samplers"][ch["sampler"].get<int>()];
    const auto values = test::read_accessor(glb, sampler["output"].get<int>());
    const int node = ch["target"]["node"].get<int>();
    const std::string path = ch["target"]["path"].get<std::string>();
    if (path == "rotation")
      for (int c = 0; c < 4; ++c) rotation[node][c] = values[size_t(k) * 4 + c];
    else if (path == "translation")
      for (int c = 0; c < 3; ++c) translation[node][c] = values[size_t(k) * 3 + c];
  }
  std::vector<int> parent(n, -1);
  for (size_t i = 0; i < n; ++i)
    if (nodes[i].contains("children"))
      for (const auto& c : nodes[i]["children"]) parent[c.get<int>()] = int(i);
  Evaluated out;
  out.global.resize(n);
  std::vector<char> done(n, 0);
  // Parents are resolved first by walking up; the hierarchy is shallow.
  std::function<void(size_t)> resolve = [&](size_t i) {
    if (done[i]) return;
    const Mat4 local = trs(translation[i].data(), rotation[i].data());
    if (parent[i] >= 0) {
      resolve(size_t(parent[i]));
      out.global[i] = mat_mul(out.global[size_t(parent[i])], local);
    } else {
      out.global[i] = local;
    }
    done[i] = 1;
  };
  for (size_t i = 0; i < n; ++i) resolve(i);
  return out;
}

}  // namespace

TEST_CASE("top4_influences keeps the four largest weights, renormalised, ties to the lower joint") {
  // dense: (3, 6)
  const float dense[3 * 6] = {0.05f, 0.4f, 0.1f,  0.3f,  0.15f, 0.0f,    // five non-zero: joint 0 (0.05) dropped
                              0.0f,  0.0f, 2.0f,  0.0f,  0.0f,  0.0f,    // one joint, unnormalised
                              0.25f, 0.0f, 0.25f, 0.25f, 0.25f, 0.25f};  // ties: joints 0, 2, 3, 4 kept
  const auto inf = output::top4_influences(dense, 3, 6);
  const double kept = 0.4 + 0.3 + 0.15 + 0.1;
  CHECK(inf.joints[0] == 1);
  CHECK(inf.joints[1] == 3);
  CHECK(inf.joints[2] == 4);
  CHECK(inf.joints[3] == 2);
  CHECK(inf.weights[1] == doctest::Approx(0.3 / kept).epsilon(1e-6));
  CHECK(inf.weights[2] == doctest::Approx(0.15 / kept).epsilon(1e-6));
  CHECK(inf.weights[3] == doctest::Approx(0.1 / kept).epsilon(1e-6));
  CHECK(inf.weights[0] == doctest::Approx(0.4 / kept).epsilon(1e-6));
  CHECK(inf.joints[4] == 2);
  CHECK(inf.weights[4] == 1.f);
  CHECK(inf.weights[5] == 0.f);
  CHECK(inf.joints[5] == 0);
  CHECK(inf.joints[8] == 0);
  CHECK(inf.joints[9] == 2);
  CHECK(inf.joints[10] == 3);
  CHECK(inf.joints[11] == 4);
  for (int v = 0; v < 3; ++v) {
    float sum = 0;
    for (int k = 0; k < 4; ++k) sum += inf.weights[v * 4 + k];
    CHECK(std::fabs(sum - 1.f) <= 1e-7f);
  }
  const float zero_row[3] = {0, 0, 0};
  CHECK_THROWS_WITH_AS(output::top4_influences(zero_row, 1, 3), doctest::Contains("no weight"), std::invalid_argument);
  const float negative[2] = {1.f, -0.1f};
  CHECK_THROWS_AS(output::top4_influences(negative, 1, 2), std::invalid_argument);
  const float nan_row[2] = {1.f, NAN};
  CHECK_THROWS_AS(output::top4_influences(nan_row, 1, 2), std::invalid_argument);
}

TEST_CASE("quaternion helpers agree with Rodrigues' formula, including near 180 degrees") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    double axis[3] = {u(rng), u(rng), u(rng)};
    const double len = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    // Angles across (0, π], the last ones within 1e-3 of π where the trace branch cannot be used.
    const double angle = i < 180 ? 3.14159 * (i + 1) / 181.0 : 3.14159265358979 - 1e-3 * (i - 180) / 20.0;
    const double aa[3] = {axis[0] / len * angle, axis[1] / len * angle, axis[2] / len * angle};
    const auto r = rodrigues(aa);
    const auto q_matrix = output::quaternion_from_matrix(r.data());
    const float aaf[3] = {float(aa[0]), float(aa[1]), float(aa[2])};
    const auto q_axis = output::quaternion_from_axis_angle(aaf);
    CHECK(q_matrix[3] >= 0.f);
    CHECK(q_axis[3] >= 0.f);
    const auto back = test::matrix_from_quaternion(q_matrix.data());
    double worst = 0;
    for (int k = 0; k < 9; ++k) worst = std::max(worst, std::fabs(back[k] - r[k]));
    CHECK(worst <= 2e-6);
    // Near π the sign of q is ambiguous (w ≈ 0): compare up to sign.
    double same = 0, flipped = 0;
    for (int k = 0; k < 4; ++k) {
      same = std::max(same, double(std::fabs(q_matrix[k] - q_axis[k])));
      flipped = std::max(flipped, double(std::fabs(q_matrix[k] + q_axis[k])));
    }
    CHECK(std::min(same, flipped) <= 2e-6);
  }
  const float zero[3] = {0, 0, 0};
  const auto identity = output::quaternion_from_axis_angle(zero);
  CHECK(identity == std::array<float, 4>{0, 0, 0, 1});
  const std::vector<float> two = {0, 0, 0, 0.f, 0.f, 1.5707964f};
  const auto batch = output::quaternions_from_axis_angles(two.data(), 2);
  CHECK(batch[3] == 1.f);
  CHECK(batch[6] == doctest::Approx(std::sqrt(0.5)).epsilon(1e-6));
}

TEST_CASE("scene.glb container, accessors, skeleton and animation read back") {
  const int64_t frames = 101;
  const auto synthetic = test::make_synthetic_scene(frames);
  const auto bytes = output::build_scene_glb(synthetic.scene);
  const test::Glb glb = test::parse_glb(bytes);
  const json& doc = glb.json;
  CHECK(doc["asset"]["version"] == "2.0");
  REQUIRE(doc["buffers"].size() == 1);
  CHECK(doc["buffers"][0]["byteLength"].get<size_t>() == glb.bin.size());
  for (const auto& view : doc["bufferViews"]) CHECK(view["byteOffset"].get<size_t>() % 4 == 0);

  REQUIRE(doc["meshes"].size() == 3);
  REQUIRE(doc["skins"].size() == 2);
  const auto& nodes = doc["nodes"];
  for (int p = 0; p < 2; ++p) {
    const auto& body = synthetic.scene.people[size_t(p)];
    const size_t vertex_count = body.rest_vertices.size() / 3, joint_count = body.parents.size();
    const auto& prim = doc["meshes"][p]["primitives"][0];
    const auto& attributes = prim["attributes"];
    const auto& position = doc["accessors"][attributes["POSITION"].get<int>()];
    CHECK(position["count"].get<size_t>() == vertex_count);
    // min/max must equal the data exactly (the validator checks this too).
    const auto positions = test::read_accessor(glb, attributes["POSITION"].get<int>());
    for (int c = 0; c < 3; ++c) {
      double lo = 1e30, hi = -1e30;
      for (size_t v = 0; v < vertex_count; ++v) {
        lo = std::min(lo, positions[v * 3 + c]);
        hi = std::max(hi, positions[v * 3 + c]);
        CHECK(positions[v * 3 + c] == double(body.rest_vertices[v * 3 + c]));
      }
      CHECK(position["min"][c].get<double>() == lo);
      CHECK(position["max"][c].get<double>() == hi);
    }
    CHECK(doc["accessors"][attributes["JOINTS_0"].get<int>()]["componentType"] == 5121);  // UNSIGNED_BYTE, J ≤ 256
    const auto joints = test::read_accessor(glb, attributes["JOINTS_0"].get<int>());
    const auto weights = test::read_accessor(glb, attributes["WEIGHTS_0"].get<int>());
    REQUIRE(joints.size() == vertex_count * 4);
    REQUIRE(weights.size() == vertex_count * 4);
    int five_way_rows = 0;
    for (size_t v = 0; v < vertex_count; ++v) {
      double sum = 0;
      for (int k = 0; k < 4; ++k) {
        CHECK(joints[v * 4 + k] < double(joint_count));
        sum += weights[v * 4 + k];
      }
      CHECK(std::fabs(sum - 1.0) <= 2e-7);
      // Rows of the dense matrix with at most 4 influences come through unchanged (after normalisation).
      const float* row = &synthetic.dense_weights[size_t(p)][v * joint_count];
      int nonzero = 0;
      double row_sum = 0;
      for (size_t j = 0; j < joint_count; ++j) {
        nonzero += row[j] > 0;
        row_sum += row[j];
      }
      if (nonzero > 4) {
        ++five_way_rows;
        continue;
      }
      for (size_t j = 0; j < joint_count; ++j) {
        double w = 0;
        for (int k = 0; k < 4; ++k)
          if (joints[v * 4 + k] == double(j)) w += weights[v * 4 + k];
        CHECK(std::fabs(w - row[j] / row_sum) <= 1e-7);
      }
    }
    CHECK(five_way_rows == 4);  // the top ring of each spine box
    const auto indices = test::read_accessor(glb, prim["indices"].get<int>());
    CHECK(indices.size() == body.triangles.size());
    for (size_t i = 0; i < indices.size(); ++i) CHECK(indices[i] == double(body.triangles[i]));

    // Skin: joint order, skeleton root, inverse bind matrices = translate(−J_j) column-major.
    const auto& skin = doc["skins"][p];
    REQUIRE(skin["joints"].size() == joint_count);
    CHECK(skin["skeleton"] == skin["joints"][0]);
    const auto ibm = test::read_accessor(glb, skin["inverseBindMatrices"].get<int>());
    REQUIRE(ibm.size() == joint_count * 16);
    for (size_t j = 0; j < joint_count; ++j) {
      for (int c = 0; c < 3; ++c) CHECK(ibm[j * 16 + 12 + c] == double(-body.rest_joints[j * 3 + c]));
      CHECK(ibm[j * 16 + 0] == 1.0);
      CHECK(ibm[j * 16 + 5] == 1.0);
      CHECK(ibm[j * 16 + 10] == 1.0);
      CHECK(ibm[j * 16 + 15] == 1.0);
      CHECK(ibm[j * 16 + 1] == 0.0);
      // Hierarchy: the node of joint j is a child of its parent's node.
      if (j > 0) {
        const int node = skin["joints"][j].get<int>();
        const int parent_node = skin["joints"][size_t(body.parents[j])].get<int>();
        const auto& children = nodes[parent_node]["children"];
        CHECK(std::find(children.begin(), children.end(), json(node)) != children.end());
      }
    }
    // The skinned mesh node: in the scene's roots, with no transform of its own.
    int mesh_node = -1;
    for (size_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].contains("skin") && nodes[i]["skin"] == p) mesh_node = int(i);
    REQUIRE(mesh_node >= 0);
    CHECK(!nodes[mesh_node].contains("translation"));
    CHECK(!nodes[mesh_node].contains("rotation"));
    CHECK(!nodes[mesh_node].contains("matrix"));
    const auto& roots = doc["scenes"][0]["nodes"];
    CHECK(std::find(roots.begin(), roots.end(), json(mesh_node)) != roots.end());
    CHECK(std::find(roots.begin(), roots.end(), skin["joints"][0]) != roots.end());
  }

  // Materials: two people in the palette's two colours, the object green and double-sided.
  const auto colour = [&](int mesh) {
    return doc["materials"][doc["meshes"][mesh]["primitives"][0]["material"].get<int>()]["pbrMetallicRoughness"]
              ["baseColorFactor"];
  };
  for (int c = 0; c < 3; ++c) {
    CHECK(colour(0)[c].get<double>() == doctest::Approx(output::kPersonColours[0][size_t(c)]));
    CHECK(colour(1)[c].get<double>() == doctest::Approx(output::kPersonColours[1][size_t(c)]));
    CHECK(colour(2)[c].get<double>() == doctest::Approx(output::kObjectColour[size_t(c)]));
  }
  CHECK(colour(0) != colour(1));

  // Animation: every sampler LINEAR, sampled at T key times k/30 exactly; one rotation channel per
  // joint, one translation for each root, translation + rotation for the object.
  REQUIRE(doc["animations"].size() == 1);
  const auto& anim = doc["animations"][0];
  CHECK(anim["channels"].size() == size_t(2 * (7 + 1) + 2));
  for (const auto& sampler : anim["samplers"]) {
    CHECK(sampler["interpolation"] == "LINEAR");
    const auto& input = doc["accessors"][sampler["input"].get<int>()];
    CHECK(input["count"].get<int64_t>() == frames);
    const auto times = test::read_accessor(glb, sampler["input"].get<int>());
    for (int64_t k = 0; k < frames; ++k) CHECK(times[size_t(k)] == double(float(double(k) / 30.0)));
    CHECK(input["min"][0].get<double>() == 0.0);
    CHECK(input["max"][0].get<double>() == double(float(100.0 / 30.0)));
    const auto& output = doc["accessors"][sampler["output"].get<int>()];
    CHECK(output["count"].get<int64_t>() == frames);
  }
}

TEST_CASE("scene.glb evaluated with glTF semantics reproduces FK/LBS and the object trajectory") {
  const int64_t frames = 101;
  const auto synthetic = test::make_synthetic_scene(frames);
  const test::Glb glb = test::parse_glb(output::build_scene_glb(synthetic.scene));
  const json& doc = glb.json;
  for (int64_t t : {int64_t(0), int64_t(37), int64_t(100)}) {
    const auto eval = evaluate_nodes(glb, t);
    for (int p = 0; p < 2; ++p) {
      const auto& body = synthetic.scene.people[size_t(p)];
      const auto& skin = doc["skins"][p];
      const auto& attributes = doc["meshes"][p]["primitives"][0]["attributes"];
      const auto positions = test::read_accessor(glb, attributes["POSITION"].get<int>());
      const auto joints = test::read_accessor(glb, attributes["JOINTS_0"].get<int>());
      const auto weights = test::read_accessor(glb, attributes["WEIGHTS_0"].get<int>());
      const auto ibm = test::read_accessor(glb, skin["inverseBindMatrices"].get<int>());
      // jointMatrix_j = global(node_j) · inverseBindMatrix_j (spec §3.7.3.1).
      std::vector<Mat4> joint_matrix(body.parents.size());
      for (size_t j = 0; j < body.parents.size(); ++j) {
        Mat4 inverse_bind;
        std::copy_n(&ibm[j * 16], 16, inverse_bind.begin());
        joint_matrix[j] = mat_mul(eval.global[skin["joints"][j].get<size_t>()], inverse_bind);
      }
      const auto expected = test::skin_body(body, t);
      double worst = 0;
      for (size_t v = 0; v < positions.size() / 3; ++v) {
        double out[3] = {0, 0, 0};
        for (int k = 0; k < 4; ++k) {
          const Mat4& m = joint_matrix[size_t(joints[v * 4 + k])];
          const double w = weights[v * 4 + k];
          for (int r = 0; r < 3; ++r)
            out[r] += w * (m[r] * positions[v * 3] + m[4 + r] * positions[v * 3 + 1] + m[8 + r] * positions[v * 3 + 2] +
                           m[12 + r]);
        }
        for (int r = 0; r < 3; ++r) worst = std::max(worst, std::fabs(out[r] - expected[v * 3 + r]));
      }
      INFO("person " << p << " frame " << t);
      CHECK(worst <= 1e-5);  // metres; float storage of quaternions and offsets
    }
    // The object node carries the trajectory.
    const auto& object_mesh_index = doc["meshes"].size() - 1;
    int object_node = -1;
    for (size_t i = 0; i < doc["nodes"].size(); ++i)
      if (doc["nodes"][i].contains("mesh") && doc["nodes"][i]["mesh"] == object_mesh_index) object_node = int(i);
    REQUIRE(object_node >= 0);
    const auto& m = eval.global[size_t(object_node)];
    const auto expected = test::object_world_vertices(synthetic.scene.object, t);
    const auto& obj = synthetic.scene.object.vertices;
    double worst = 0;
    for (size_t v = 0; v < obj.size() / 3; ++v)
      for (int r = 0; r < 3; ++r) {
        const double got = m[r] * obj[v * 3] + m[4 + r] * obj[v * 3 + 1] + m[8 + r] * obj[v * 3 + 2] + m[12 + r];
        worst = std::max(worst, std::fabs(got - expected[v * 3 + r]));
      }
    CHECK(worst <= 1e-5);
  }
}

TEST_CASE("Khronos glTF validator: zero errors on the synthetic scene and on edge cases") {
  const std::string dir = test::temp_dir("gltf_validator");
  struct Case {
    std::string label;
    output::SceneInput scene;
  };
  std::vector<Case> cases;
  cases.push_back({"two people and a box, T = 101", test::make_synthetic_scene(101).scene});
  cases.push_back({"one frame", test::make_synthetic_scene(1).scene});
  {
    // A trajectory padded with all-zero matrices (the release's padding) and an object mesh with more
    // than 65535 vertices, which needs 32-bit indices.
    auto scene = test::make_synthetic_scene(40).scene;
    for (int64_t t = 30; t < 40; ++t) std::fill_n(&scene.object.poses[size_t(t) * 16], 16, 0.f);
    auto& object = scene.object;
    object.vertices.clear();
    object.triangles.clear();
    const int n = 300;  // a (n × n) grid sheet: 90000 vertices
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        object.vertices.insert(object.vertices.end(), {0.4f * i / (n - 1) - 0.2f, 0.f, 0.4f * j / (n - 1) - 0.2f});
    for (int i = 0; i + 1 < n; ++i)
      for (int j = 0; j + 1 < n; ++j) {
        const uint32_t a = uint32_t(i * n + j), b = a + 1, c = a + uint32_t(n), d = c + 1;
        object.triangles.insert(object.triangles.end(), {a, b, d, a, d, c});
      }
    cases.push_back({"padded trajectory, 90000-vertex object", scene});
  }
  {
    // A 300-joint chain: more than 256 joints, so JOINTS_0 must be UNSIGNED_SHORT.
    auto scene = test::make_synthetic_scene(4).scene;
    auto& body = scene.people[1];
    const int joints = 300;
    body.parents.resize(joints);
    body.rest_joints.resize(size_t(joints) * 3);
    body.joint_names.resize(joints);
    for (int j = 0; j < joints; ++j) {
      body.parents[size_t(j)] = j - 1;
      body.rest_joints[size_t(j) * 3] = 0.01f * float(j);
      body.rest_joints[size_t(j) * 3 + 1] = 1.f;
      body.rest_joints[size_t(j) * 3 + 2] = 0.f;
      body.joint_names[size_t(j)] = "link" + std::to_string(j);
    }
    const size_t vertex_count = body.rest_vertices.size() / 3;
    for (size_t v = 0; v < vertex_count; ++v) {
      body.influences.joints[v * 4] = uint16_t((v * 37) % joints);
      body.influences.weights[v * 4] = 1.f;
      for (int k = 1; k < 4; ++k) {
        body.influences.joints[v * 4 + k] = 0;
        body.influences.weights[v * 4 + k] = 0.f;
      }
    }
    body.local_rotations.assign(size_t(scene.frames) * joints * 4, 0.f);
    for (size_t q = 0; q < body.local_rotations.size() / 4; ++q) {
      body.local_rotations[q * 4 + 2] = 0.0087f;  // about 1° about z per link
      body.local_rotations[q * 4 + 3] = std::sqrt(1.f - 0.0087f * 0.0087f);
    }
    const test::Glb glb = test::parse_glb(output::build_scene_glb(scene));
    const auto& attributes = glb.json["meshes"][1]["primitives"][0]["attributes"];
    CHECK(glb.json["accessors"][attributes["JOINTS_0"].get<int>()]["componentType"] == 5123);
    cases.push_back({"300-joint chain (UNSIGNED_SHORT joints)", scene});
  }
  std::vector<std::string> paths;
  for (size_t i = 0; i < cases.size(); ++i) {
    paths.push_back(dir + "/scene" + std::to_string(i) + ".glb");
    output::write_scene_glb(paths.back(), cases[i].scene);
  }
  const auto reports = test::run_gltf_validator(paths);
  if (reports.empty()) return;  // skip message printed
  for (size_t i = 0; i < cases.size(); ++i) {
    test::print_validator_issues(cases[i].label, reports[i]);
    INFO(cases[i].label);
    CHECK(reports[i]["issues"]["numErrors"].get<int>() == 0);
    CHECK(reports[i]["info"]["animationCount"].get<int>() == 1);
  }
}

TEST_CASE("the validator harness does report errors: a POSITION max that does not match the data") {
  const test::Glb glb = test::parse_glb(output::build_scene_glb(test::make_synthetic_scene(3).scene));
  json doc = glb.json;
  const int position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>();
  doc["accessors"][position]["max"][1] = 123.0;
  // Re-assemble the GLB with the altered JSON (same BIN chunk).
  std::string text = doc.dump();
  while (text.size() % 4 != 0) text.push_back(' ');
  std::vector<uint8_t> bytes;
  auto put = [&bytes](uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes.push_back(uint8_t(v >> (8 * i)));
  };
  put(0x46546C67u);
  put(2);
  put(uint32_t(12 + 8 + text.size() + 8 + glb.bin.size()));
  put(uint32_t(text.size()));
  put(0x4E4F534Au);
  bytes.insert(bytes.end(), text.begin(), text.end());
  put(uint32_t(glb.bin.size()));
  put(0x004E4942u);
  bytes.insert(bytes.end(), glb.bin.begin(), glb.bin.end());
  const std::string path = test::temp_dir("gltf_validator_negative") + "/broken.glb";
  {
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  const auto run = test::run_gltf_validator(path);
  if (!run.ran) return;
  CHECK(run.report["issues"]["numErrors"].get<int>() >= 1);
  bool found = false;
  for (const auto& m : run.report["issues"]["messages"]) found |= m["code"] == "ACCESSOR_MAX_MISMATCH";
  CHECK(found);
}

TEST_CASE("padding frames of the trajectory hold the neighbouring pose") {
  auto scene = test::make_synthetic_scene(12).scene;
  for (int64_t t : {0, 1, 10, 11}) std::fill_n(&scene.object.poses[size_t(t) * 16], 16, 0.f);
  const test::Glb glb = test::parse_glb(output::build_scene_glb(scene));
  const auto& anim = glb.json["animations"][0];
  const auto& channels = anim["channels"];
  const auto& translation_channel = channels[channels.size() - 2];
  REQUIRE(translation_channel["target"]["path"] == "translation");
  const auto values =
      test::read_accessor(glb, anim["samplers"][translation_channel["sampler"].get<int>()]["output"].get<int>());
  for (int c = 0; c < 3; ++c) {
    CHECK(values[0 * 3 + c] == double(scene.object.poses[2 * 16 + c * 4 + 3]));  // before the first valid frame
    CHECK(values[1 * 3 + c] == double(scene.object.poses[2 * 16 + c * 4 + 3]));
    CHECK(values[10 * 3 + c] == double(scene.object.poses[9 * 16 + c * 4 + 3]));  // after the last one
    CHECK(values[11 * 3 + c] == double(scene.object.poses[9 * 16 + c * 4 + 3]));
  }
}

TEST_CASE("bad scene input: a clear error and no file") {
  const std::string dir = test::temp_dir("gltf_bad");
  const std::string path = dir + "/scene.glb";
  const auto base = test::make_synthetic_scene(5).scene;
  auto expect_rejected = [&](output::SceneInput scene, const std::string& fragment) {
    INFO("expected an error containing: " << fragment);
    CHECK_THROWS_WITH_AS(output::write_scene_glb(path, scene), doctest::Contains(fragment.c_str()),
                         std::invalid_argument);
    CHECK(std::filesystem::is_empty(dir));
  };
  {
    auto s = base;
    s.people[0].parents[3] = 5;
    expect_rejected(s, "parents[3]");
  }
  {
    auto s = base;
    s.people[1].triangles[7] = 100000;
    expect_rejected(s, "person1: triangles: index 100000");
  }
  {
    auto s = base;
    s.people[0].rest_vertices[4] = NAN;
    expect_rejected(s, "rest_vertices: holds a NaN");
  }
  {
    auto s = base;
    s.people[0].local_rotations.pop_back();
    expect_rejected(s, "local_rotations: expected (5, 7, 4)");
  }
  {
    auto s = base;
    s.people[0].local_rotations[3] = 2.f;  // frame 0, joint 0: norm ≈ 2
    expect_rejected(s, "has norm");
  }
  {
    auto s = base;
    s.people[1].joint_names[4] = "spine";
    expect_rejected(s, "'spine' appears twice");
  }
  {
    auto s = base;
    s.people[0].influences.weights[0] = 0.5f;
    expect_rejected(s, "weights sum to");
  }
  {
    auto s = base;
    s.people[0].influences.joints[0] = 9;
    expect_rejected(s, "names joint 9 of 7");
  }
  {
    auto s = base;
    s.people[0].root_translation.resize(3);
    expect_rejected(s, "root_translation: expected (5, 3)");
  }
  {
    auto s = base;
    s.frames = 0;
    expect_rejected(s, "frames: expected T ≥ 1");
  }
  {
    auto s = base;
    for (int i = 0; i < 3; ++i) s.object.poses[2 * 16 + i * 5] *= 1.5f;  // scaled, not a rotation
    expect_rejected(s, "frame 2: the rotation block is");
  }
  {
    auto s = base;
    std::fill(s.object.poses.begin(), s.object.poses.end(), 0.f);
    expect_rejected(s, "every frame is an all-zero");
  }
  {
    auto s = base;
    s.object.poses[16 * 3 + 14] = 0.5f;
    expect_rejected(s, "frame 3: the last row");
  }
  {
    auto s = base;
    s.object.triangles.clear();
    expect_rejected(s, "box: triangles: expected (F, 3)");
  }
  {
    auto s = base;
    s.people[1].name = "person0";
    expect_rejected(s, "two people share");
  }
}

TEST_CASE("scene.glb is written atomically: an unwritable path leaves nothing, an old file is replaced whole") {
  const std::string dir = test::temp_dir("gltf_atomic");
  const auto scene = test::make_synthetic_scene(3).scene;
  CHECK_THROWS_AS(output::write_scene_glb(dir + "/missing_folder/scene.glb", scene), std::runtime_error);
  CHECK(std::filesystem::is_empty(dir));
  const std::string path = dir + "/scene.glb";
  { std::ofstream(path) << "old content"; }
  output::write_scene_glb(path, scene);
  CHECK(read_bytes(path) == output::build_scene_glb(scene));
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  CHECK(files == 1);  // no temporary left behind
}
