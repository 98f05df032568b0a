// engine/body/synthetic_body.cpp — the deterministic generator of the stand-in SMPL-X body (see synthetic_body.h).
//
// Geometry: every body part is a closed "sweep": rings of M vertices on ellipses centred at stations along the
// part, closed at both ends by elliptical caps ending in a pole vertex. Each ring is sampled at uniform angles,
// so its centroid is exactly its centre: the J_regressor row of a joint is the uniform average of one ring
// centred on that joint, which reproduces the joint from the template and moves with the mesh under shape
// blending. Parts overlap at the joints (closed components, not welded), so every edge has exactly two faces.
// Joint positions follow the real SMPL-X neutral rest pose approximately (values chosen by us, rounded).
#include "engine/body/synthetic_body.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <vector>

namespace stacom::body {

const char* const kSmplxJointNames[kSmplxJoints] = {"pelvis",
                                                    "left_hip",
                                                    "right_hip",
                                                    "spine1",
                                                    "left_knee",
                                                    "right_knee",
                                                    "spine2",
                                                    "left_ankle",
                                                    "right_ankle",
                                                    "spine3",
                                                    "left_foot",
                                                    "right_foot",
                                                    "neck",
                                                    "left_collar",
                                                    "right_collar",
                                                    "head",
                                                    "left_shoulder",
                                                    "right_shoulder",
                                                    "left_elbow",
                                                    "right_elbow",
                                                    "left_wrist",
                                                    "right_wrist",
                                                    "jaw",
                                                    "left_eye_smplhf",
                                                    "right_eye_smplhf",
                                                    "left_index1",
                                                    "left_index2",
                                                    "left_index3",
                                                    "left_middle1",
                                                    "left_middle2",
                                                    "left_middle3",
                                                    "left_pinky1",
                                                    "left_pinky2",
                                                    "left_pinky3",
                                                    "left_ring1",
                                                    "left_ring2",
                                                    "left_ring3",
                                                    "left_thumb1",
                                                    "left_thumb2",
                                                    "left_thumb3",
                                                    "right_index1",
                                                    "right_index2",
                                                    "right_index3",
                                                    "right_middle1",
                                                    "right_middle2",
                                                    "right_middle3",
                                                    "right_pinky1",
                                                    "right_pinky2",
                                                    "right_pinky3",
                                                    "right_ring1",
                                                    "right_ring2",
                                                    "right_ring3",
                                                    "right_thumb1",
                                                    "right_thumb2",
                                                    "right_thumb3"};

const int kSmplxParents[kSmplxJoints] = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,  9,  12, 13, 14, 16,
                                         17, 18, 19, 15, 15, 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20,
                                         37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};

const char* const kHalpeNames[kHalpeKeypoints] = {
    "Nose",   "LEye",   "REye",    "LEar",    "REar",      "LShoulder", "RShoulder", "LElbow", "RElbow",
    "LWrist", "RWrist", "LHip",    "RHip",    "LKnee",     "RKnee",     "LAnkle",    "RAnkle", "Head",
    "Neck",   "Hip",    "LBigToe", "RBigToe", "LSmallToe", "RSmallToe", "LHeel",     "RHeel"};

namespace {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
Vec3 normalized(Vec3 a) { return (1.0 / std::sqrt(dot(a, a))) * a; }
Vec3 mirror(Vec3 a) { return {-a.x, a.y, a.z}; }

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

constexpr double kPi = 3.14159265358979323846;
constexpr double kFloorY = -1.31;  // sole height; the head top is at +0.39 → 1.70 m

// Rest joint positions (metres, Y up, facing +Z, left = +X).
std::array<Vec3, kSmplxJoints> rest_joints() {
  std::array<Vec3, kSmplxJoints> j{};
  j[0] = {0, -0.35, 0.01};
  j[1] = {0.06, -0.44, -0.01};
  j[3] = {0, -0.24, -0.02};
  j[4] = {0.11, -0.82, -0.01};
  j[6] = {0, -0.11, -0.01};
  j[7] = {0.08, -1.22, -0.05};
  j[9] = {0, -0.05, 0.01};
  j[10] = {0.12, -1.28, 0.07};
  j[12] = {0, 0.11, -0.02};
  j[13] = {0.045, 0.03, -0.01};
  j[15] = {0, 0.27, 0.0};
  j[16] = {0.175, 0.085, -0.02};
  j[18] = {0.44, 0.055, -0.04};
  j[20] = {0.69, 0.063, -0.04};
  j[22] = {0, 0.235, 0.03};
  j[23] = {0.032, 0.30, 0.075};
  // Fingers of the left hand: first joint relative to the wrist, then segment lengths along +X.
  const Vec3 wrist = j[20];
  struct Finger {
    int first;
    Vec3 base;
    double len1, len2;
  };
  const Finger fingers[5] = {{25, {0.095, -0.005, 0.025}, 0.035, 0.025},   // index
                             {28, {0.098, -0.003, 0.003}, 0.038, 0.027},   // middle
                             {31, {0.078, -0.010, -0.040}, 0.025, 0.020},  // pinky
                             {34, {0.090, -0.006, -0.020}, 0.035, 0.025},  // ring
                             {37, {0.025, -0.015, 0.025}, 0.0, 0.0}};      // thumb (explicit below)
  for (const Finger& f : fingers) {
    j[f.first] = wrist + f.base;
    j[f.first + 1] = j[f.first] + Vec3{f.len1, 0, 0};
    j[f.first + 2] = j[f.first + 1] + Vec3{f.len2, 0, 0};
  }
  j[38] = j[37] + Vec3{0.025, -0.005, 0.02};
  j[39] = j[38] + Vec3{0.02, 0.0, 0.018};
  // Right side mirrors the left.
  const int pairs[][2] = {{1, 2}, {4, 5}, {7, 8}, {10, 11}, {13, 14}, {16, 17}, {18, 19}, {20, 21}, {23, 24}};
  for (const auto& p : pairs) j[p[1]] = mirror(j[p[0]]);
  for (int f = 25; f < 40; ++f) j[f + 15] = mirror(j[f]);
  return j;
}

enum class Part { Torso, Head, Neck, Jaw, Eye, Collar, UpperArm, Forearm, Palm, Finger, Thigh, Shin, Foot };

struct Station {
  Vec3 c;
  double a, b;  // ellipse semi-axes along u and w
};

struct VertexInfo {
  Part part;
  int joint;    // the part's own joint
  int side;     // +1 left, −1 right, 0 centre
  double t;     // position along the part, 0 at the first station, 1 at the last (caps beyond)
  Vec3 center;  // centre of the vertex's ring (the pole for pole vertices)
};

struct Builder {
  std::vector<Vec3> verts;                    // (V)
  std::vector<VertexInfo> info;               // (V)
  std::vector<std::array<int32_t, 3>> faces;  // (F)

  // Adds a closed sweep; returns the first vertex of each station's ring (M vertices each).
  std::vector<int> add_sweep(const std::vector<Station>& st, Vec3 u, Vec3 w, int M, int cap_rings, double cap0,
                             double cap1, Part part, int joint, int side) {
    const Vec3 d = normalized(cross(u, w));
    struct Ring {
      Vec3 c;
      double a, b, t;
      int station;
    };
    // Axis parameter of a point: its projection on d relative to the first station, over the total length.
    const double s0 = dot(st.front().c, d), len = std::max(1e-9, dot(st.back().c, d) - s0);
    std::vector<Ring> rings;
    for (int i = cap_rings; i >= 1; --i) {  // start cap, outermost first
      const double phi = 0.5 * kPi * i / (cap_rings + 1);
      const Vec3 c = st.front().c - (cap0 * std::sin(phi)) * d;
      rings.push_back({c, st.front().a * std::cos(phi), st.front().b * std::cos(phi), (dot(c, d) - s0) / len, -1});
    }
    for (size_t i = 0; i < st.size(); ++i)
      rings.push_back({st[i].c, st[i].a, st[i].b, (dot(st[i].c, d) - s0) / len, static_cast<int>(i)});
    for (int i = 1; i <= cap_rings; ++i) {  // end cap
      const double phi = 0.5 * kPi * i / (cap_rings + 1);
      const Vec3 c = st.back().c + (cap1 * std::sin(phi)) * d;
      rings.push_back({c, st.back().a * std::cos(phi), st.back().b * std::cos(phi), (dot(c, d) - s0) / len, -1});
    }
    std::vector<int> station_first(st.size(), -1);
    const int pole0 = static_cast<int>(verts.size());
    const Vec3 p0 = st.front().c - cap0 * d;
    verts.push_back(p0);
    info.push_back({part, joint, side, (dot(p0, d) - s0) / len, p0});
    std::vector<int> ring_first;
    for (const Ring& r : rings) {
      ring_first.push_back(static_cast<int>(verts.size()));
      if (r.station >= 0) station_first[r.station] = ring_first.back();
      for (int m = 0; m < M; ++m) {
        const double th = 2 * kPi * m / M;
        const Vec3 p = r.c + (r.a * std::cos(th)) * u + (r.b * std::sin(th)) * w;
        verts.push_back(p);
        info.push_back({part, joint, side, r.t, r.c});
      }
    }
    const int pole1 = static_cast<int>(verts.size());
    const Vec3 p1 = st.back().c + cap1 * d;
    verts.push_back(p1);
    info.push_back({part, joint, side, (dot(p1, d) - s0) / len, p1});
    // Faces: u × w = d, so (m, m+1) runs counter-clockwise seen from +d; outward normals need the winding below.
    const size_t first_face = faces.size();
    for (int m = 0; m < M; ++m) {
      const int m1 = (m + 1) % M;
      faces.push_back({pole0, ring_first.front() + m1, ring_first.front() + m});
      for (size_t r = 0; r + 1 < ring_first.size(); ++r) {
        const int a0 = ring_first[r] + m, a1 = ring_first[r] + m1, b0 = ring_first[r + 1] + m,
                  b1 = ring_first[r + 1] + m1;
        faces.push_back({a0, a1, b1});
        faces.push_back({a0, b1, b0});
      }
      faces.push_back({pole1, ring_first.back() + m, ring_first.back() + m1});
    }
    // Make the component's orientation outward: its signed volume must be positive.
    double vol = 0;
    for (size_t f = first_face; f < faces.size(); ++f)
      vol += dot(verts[faces[f][0]], cross(verts[faces[f][1]], verts[faces[f][2]]));
    if (vol < 0)
      for (size_t f = first_face; f < faces.size(); ++f) std::swap(faces[f][1], faces[f][2]);
    return station_first;
  }
};

// A frame (u, w) perpendicular to direction d.
void frame_for(Vec3 d, Vec3& u, Vec3& w) {
  d = normalized(d);
  const Vec3 ref = std::fabs(d.y) < 0.9 ? Vec3{0, 1, 0} : Vec3{0, 0, 1};
  u = normalized(cross(ref, d));
  w = cross(d, u);
}

// Stations from p0 to p1 with radii interpolated between (a0, b0) and (a1, b1), plus an optional bulge.
std::vector<Station> straight(Vec3 p0, Vec3 p1, int n, double a0, double b0, double a1, double b1,
                              double bulge_at = 0.5, double bulge = 0.0) {
  std::vector<Station> st;
  for (int i = 0; i < n; ++i) {
    const double s = double(i) / (n - 1);
    const double g = 1 + bulge * std::exp(-std::pow((s - bulge_at) / 0.25, 2));
    st.push_back({p0 + s * (p1 - p0), g * (a0 + s * (a1 - a0)), g * (b0 + s * (b1 - b0))});
  }
  return st;
}

}  // namespace

SyntheticBody make_synthetic_body() {
  const std::array<Vec3, kSmplxJoints> J = rest_joints();
  Builder B;
  // ring_of[j]: first vertex of the ring centred on joint j, with its vertex count.
  std::array<int, kSmplxJoints> ring_of{}, ring_size{};
  ring_of.fill(-1);
  auto set_ring = [&](int joint, int first, int M) { ring_of[joint] = first, ring_size[joint] = M; };

  // Torso: horizontal rings (u = X, w = Z, axis Y) centred on pelvis, spine1..3 at their joints.
  {
    struct Level {
      double y, a, b;
      int joint;
    };
    const Level levels[] = {{-0.50, 0.10, 0.075, -1}, {-0.44, 0.165, 0.10, -1}, {-0.35, 0.16, 0.105, 0},
                            {-0.30, 0.15, 0.10, -1},  {-0.24, 0.145, 0.10, 3},  {-0.175, 0.145, 0.103, -1},
                            {-0.11, 0.15, 0.105, 6},  {-0.05, 0.16, 0.11, 9},   {0.03, 0.175, 0.105, -1},
                            {0.08, 0.17, 0.095, -1},  {0.12, 0.13, 0.075, -1}};
    std::vector<Station> st;
    for (const Level& l : levels) {
      Vec3 c{0, l.y, 0.0};
      if (l.joint >= 0)
        c = J[l.joint];
      else
        c.z = -0.01;
      st.push_back({c, l.a, l.b});
    }
    // u × w must be +Y: u = Z, w = X.
    const std::vector<int> first = B.add_sweep(st, {0, 0, 1}, {1, 0, 0}, 24, 3, 0.04, 0.04, Part::Torso, 0, 0);
    for (size_t i = 0; i < std::size(levels); ++i)
      if (levels[i].joint >= 0) set_ring(levels[i].joint, first[i], 24);
  }
  // Neck (12 → 15) and head ellipsoid.
  {
    Vec3 u, w;
    frame_for(J[15] - J[12], u, w);
    const auto f =
        B.add_sweep(straight(J[12], J[15], 5, 0.055, 0.05, 0.05, 0.05), u, w, 16, 1, 0.02, 0.02, Part::Neck, 12, 0);
    set_ring(12, f.front(), 16);
    set_ring(15, f.back(), 16);
    const Vec3 hc{0, 0.295, 0.01};
    const double ry = 0.095, ax = 0.075, bz = 0.09;
    std::vector<Station> st;
    for (int i = 0; i < 9; ++i) {
      const double phi = -kPi / 3 + (2 * kPi / 3) * i / 8;
      st.push_back({hc + Vec3{0, ry * std::sin(phi), 0}, ax * std::cos(phi), bz * std::cos(phi)});
    }
    B.add_sweep(st, {0, 0, 1}, {1, 0, 0}, 20, 3, ry * (1 - std::sin(kPi / 3)), ry * (1 - std::sin(kPi / 3)), Part::Head,
                15, 0);
    // Jaw: from the jaw joint forward to the chin.
    frame_for(Vec3{0, -0.02, 0.065}, u, w);
    const auto fj = B.add_sweep(straight(J[22], J[22] + Vec3{0, -0.02, 0.065}, 4, 0.035, 0.02, 0.03, 0.018), u, w, 12,
                                1, 0.01, 0.015, Part::Jaw, 22, 0);
    set_ring(22, fj.front(), 12);
    // Eyes: small ellipsoids along Z whose middle ring is centred on the eye joint.
    for (int e : {23, 24}) {
      std::vector<Station> es;
      for (int i = -1; i <= 1; ++i) {
        const double phi = i * kPi / 6;
        es.push_back({J[e] + Vec3{0, 0, 0.012 * std::sin(phi)}, 0.012 * std::cos(phi), 0.012 * std::cos(phi)});
      }
      const auto fe = B.add_sweep(es, {1, 0, 0}, {0, 1, 0}, 10, 1, 0.006, 0.006, Part::Eye, e, e == 23 ? 1 : -1);
      set_ring(e, fe[1], 10);
    }
  }
  // Arms and hands, both sides.
  for (int side : {1, -1}) {
    const bool left = side > 0;
    const int collar = left ? 13 : 14, shoulder = left ? 16 : 17, elbow = left ? 18 : 19, wrist = left ? 20 : 21;
    Vec3 u, w;
    frame_for(J[shoulder] - J[collar], u, w);
    auto f = B.add_sweep(straight(J[collar], J[shoulder], 5, 0.055, 0.06, 0.06, 0.055), u, w, 12, 1, 0.02, 0.03,
                         Part::Collar, collar, side);
    set_ring(collar, f.front(), 12);
    frame_for(J[elbow] - J[shoulder], u, w);
    f = B.add_sweep(straight(J[shoulder], J[elbow], 9, 0.052, 0.05, 0.04, 0.038, 0.35, 0.08), u, w, 16, 2, 0.035, 0.03,
                    Part::UpperArm, shoulder, side);
    set_ring(shoulder, f.front(), 16);
    frame_for(J[wrist] - J[elbow], u, w);
    f = B.add_sweep(straight(J[elbow], J[wrist], 9, 0.04, 0.038, 0.028, 0.022, 0.3, 0.1), u, w, 16, 2, 0.03, 0.02,
                    Part::Forearm, elbow, side);
    set_ring(elbow, f.front(), 16);
    const int middle1 = left ? 28 : 43;
    frame_for(J[middle1] - J[wrist], u, w);
    f = B.add_sweep(straight(J[wrist], J[middle1], 7, 0.038, 0.016, 0.045, 0.014), u, w, 12, 1, 0.012, 0.012,
                    Part::Palm, wrist, side);
    set_ring(wrist, f.front(), 12);
    // 15 finger segments: each from its joint to the next (the last to an extrapolated tip).
    const int first_finger = left ? 25 : 40;
    for (int fgr = 0; fgr < 5; ++fgr)
      for (int s = 0; s < 3; ++s) {
        const int j = first_finger + fgr * 3 + s;
        const Vec3 p0 = J[j];
        const Vec3 p1 = s < 2 ? J[j + 1] : J[j] + 0.85 * (J[j] - J[j - 1]);
        const double r = (fgr == 4 ? 0.011 : (fgr == 2 ? 0.0075 : 0.009)) * (1 - 0.1 * s);
        frame_for(p1 - p0, u, w);
        f = B.add_sweep(straight(p0, p1, 3, r, r * 0.85, r * 0.9, r * 0.8), u, w, 6, 1, r * 0.8, r * 0.9, Part::Finger,
                        j, side);
        set_ring(j, f.front(), 6);
      }
  }
  // Legs and feet.
  for (int side : {1, -1}) {
    const bool left = side > 0;
    const int hip = left ? 1 : 2, knee = left ? 4 : 5, ankle = left ? 7 : 8, foot = left ? 10 : 11;
    Vec3 u, w;
    frame_for(J[knee] - J[hip], u, w);
    auto f = B.add_sweep(straight(J[hip], J[knee], 9, 0.085, 0.085, 0.055, 0.055, 0.25, 0.05), u, w, 16, 2, 0.05, 0.03,
                         Part::Thigh, hip, side);
    set_ring(hip, f.front(), 16);
    frame_for(J[ankle] - J[knee], u, w);
    f = B.add_sweep(straight(J[knee], J[ankle], 9, 0.055, 0.055, 0.038, 0.035, 0.3, 0.12), u, w, 16, 2, 0.03, 0.03,
                    Part::Shin, knee, side);
    set_ring(knee, f.front(), 16);
    set_ring(ankle, f.back(), 16);
    // Foot: rings in the X–Y plane from the heel to the toes, the ball ring centred on the foot joint.
    const double sx = side;
    std::vector<Station> st = {{{sx * 0.08, -1.275, -0.09}, 0.035, 0.035},
                               {{sx * 0.085, -1.27, -0.04}, 0.04, 0.04},
                               {{sx * 0.10, -1.275, 0.01}, 0.045, 0.035},
                               {J[foot], 0.05, 0.03},
                               {{sx * 0.13, -1.29, 0.14}, 0.045, 0.02}};
    // u × w must be +Z: u = X, w = Y.
    f = B.add_sweep(st, {1, 0, 0}, {0, 1, 0}, 16, 2, 0.03, 0.03, Part::Foot, ankle, side);
    set_ring(foot, f[3], 16);
  }

  const int V = static_cast<int>(B.verts.size());
  const int NJ = kSmplxJoints;

  // ---- Skinning weights: (V, J), smooth blends to the parent near a part's start and the child near its end.
  std::vector<float> weights(static_cast<size_t>(V) * NJ, 0.0f);  // weights: (V, J)
  auto child_of = [](int j) -> int {
    for (int c = 0; c < kSmplxJoints; ++c)
      if (kSmplxParents[c] == j && c < 22) return c;  // a body child (fingers handled separately)
    return -1;
  };
  for (int v = 0; v < V; ++v) {
    const VertexInfo& in = B.info[v];
    const Vec3 p = B.verts[v];
    double wj[kSmplxJoints] = {};
    switch (in.part) {
      case Part::Torso: {
        // Linear blend along the spine chain by height, then toward the collars (top sides) and hips (bottom).
        const int chain[4] = {0, 3, 6, 9};
        const double ys[4] = {J[0].y, J[3].y, J[6].y, J[9].y};
        if (p.y <= ys[0])
          wj[0] = 1;
        else if (p.y >= ys[3])
          wj[9] = 1;
        else
          for (int i = 0; i < 3; ++i)
            if (p.y >= ys[i] && p.y <= ys[i + 1]) {
              const double s = (p.y - ys[i]) / (ys[i + 1] - ys[i]);
              wj[chain[i]] = 1 - s, wj[chain[i + 1]] = s;
            }
        const double to_collar = 0.6 * smoothstep(0.0, 0.1, p.y) * smoothstep(0.06, 0.16, std::fabs(p.x));
        const double to_hip = 0.5 * smoothstep(-0.38, -0.48, p.y) * smoothstep(0.02, 0.1, std::fabs(p.x));
        for (double& x : wj) x *= 1 - to_collar - to_hip;
        wj[p.x >= 0 ? 13 : 14] += to_collar;
        wj[p.x >= 0 ? 1 : 2] += to_hip;
        break;
      }
      case Part::Head:
        wj[15] = 1;
        break;
      case Part::Eye:
        wj[in.joint] = 1;
        break;
      case Part::Foot: {
        const double s = smoothstep(0.55, 0.75, in.t);  // toes bend at the foot joint
        wj[in.joint] = 1 - s;
        wj[in.joint + 3] = s;  // 7 → 10, 8 → 11
        break;
      }
      default: {
        const int j = in.joint, parent = kSmplxParents[j];
        int child = child_of(j);
        if (in.part == Part::Palm || in.part == Part::Jaw) child = -1;        // fingers/chin are separate parts
        if (in.part == Part::Finger) child = (j - 25) % 3 == 2 ? -1 : j + 1;  // the third segment ends at the tip
        const double to_parent = parent >= 0 ? 0.5 * (1 - smoothstep(-0.05, 0.2, in.t)) : 0.0;
        const double to_child = child >= 0 ? 0.5 * smoothstep(0.8, 1.05, in.t) : 0.0;
        wj[j] = 1 - to_parent - to_child;
        if (parent >= 0) wj[parent] += to_parent;
        if (child >= 0) wj[child] += to_child;
        break;
      }
    }
    double sum = 0;
    for (double x : wj) sum += x;
    for (int j = 0; j < NJ; ++j) weights[static_cast<size_t>(v) * NJ + j] = static_cast<float>(wj[j] / sum);
  }

  // ---- Shape directions: 10 shape + 10 (zero) expression columns, (V, 3, 20).
  constexpr int kShape = 10, kCols = 20;
  std::vector<float> shapedirs(static_cast<size_t>(V) * 3 * kCols, 0.0f);  // shapedirs: (V, 3, 20)
  const Vec3 head_center{0, 0.295, 0.01};
  for (int v = 0; v < V; ++v) {
    const VertexInfo& in = B.info[v];
    const Vec3 p = B.verts[v];
    const Vec3 r = p - in.center;  // radial offset within the ring
    const double sx = p.x >= 0 ? 1 : -1;
    const bool leg = in.part == Part::Thigh || in.part == Part::Shin || in.part == Part::Foot;
    const bool arm =
        in.part == Part::UpperArm || in.part == Part::Forearm || in.part == Part::Palm || in.part == Part::Finger;
    const bool limb = leg || in.part == Part::UpperArm || in.part == Part::Forearm;
    const bool headish = in.part == Part::Head || in.part == Part::Eye || in.part == Part::Jaw;
    Vec3 d[kShape];
    // 0 stature: uniform scale about the floor point (≈ +6 cm per unit).
    d[0] = 0.035 * (p - Vec3{0, kFloorY, 0});
    // 1 girth: radial growth (less for the head and hands).
    d[1] = (headish ? 0.03 : (in.part == Part::Finger || in.part == Part::Palm ? 0.05 : 0.12)) * r;
    // 2 leg length: leg vertices move down in proportion to their depth below the hips (feet by 6 cm).
    if (leg) d[2] = {0, -0.06 * std::clamp((-0.44 - p.y) / (-0.44 - kFloorY), 0.0, 1.0), 0};
    // 3 arm length: arm vertices move outward in proportion to their distance from the shoulder (hands by 5 cm).
    if (arm) d[3] = {sx * 0.05 * std::clamp((std::fabs(p.x) - 0.175) / 0.515, 0.0, 1.0), 0, 0};
    // 4 shoulder width: arms and collars shift outward, the upper torso widens.
    if (arm || in.part == Part::Collar) d[4] = {sx * 0.02 * smoothstep(0.04, 0.175, std::fabs(p.x)), 0, 0};
    if (in.part == Part::Torso) d[4] = {0.15 * p.x * smoothstep(-0.05, 0.1, p.y), 0, 0};
    // 5 belly: the front of the torso grows around the navel height.
    if (in.part == Part::Torso)
      d[5] = {0, 0, 0.3 * r.z * (r.z > 0 ? 1.0 : 0.3) * std::exp(-std::pow((p.y + 0.15) / 0.12, 2))};
    // 6 hip width: the lower torso widens and the legs move apart.
    if (in.part == Part::Torso) d[6] = {0.2 * r.x * smoothstep(-0.2, -0.42, p.y), 0, 0};
    if (leg) d[6] = {sx * 0.015, 0, 0};
    // 7 torso length: everything above the waist moves up (the torso stretches).
    if (in.part == Part::Torso)
      d[7] = {0, 0.05 * smoothstep(-0.35, 0.12, p.y), 0};
    else if (!leg)
      d[7] = {0, 0.05, 0};
    // 8 head size: head, eyes and jaw scale about the head centre.
    if (headish) d[8] = 0.08 * (p - head_center);
    // 9 limb thickness against the torso.
    if (limb) d[9] = 0.15 * r;
    if (in.part == Part::Torso) d[9] = -0.05 * r;
    for (int b = 0; b < kShape; ++b) {
      shapedirs[(static_cast<size_t>(v) * 3 + 0) * kCols + b] = static_cast<float>(d[b].x);
      shapedirs[(static_cast<size_t>(v) * 3 + 1) * kCols + b] = static_cast<float>(d[b].y);
      shapedirs[(static_cast<size_t>(v) * 3 + 2) * kCols + b] = static_cast<float>(d[b].z);
    }
  }

  // ---- J_regressor: (J, V), the uniform average of each joint's ring.
  std::vector<float> jreg(static_cast<size_t>(NJ) * V, 0.0f);  // J_regressor: (J, V)
  for (int j = 0; j < NJ; ++j)
    for (int m = 0; m < ring_size[j]; ++m) jreg[static_cast<size_t>(j) * V + ring_of[j] + m] = 1.0f / ring_size[j];

  // ---- Halpe-26: rings for the limb joints, nearest surface vertices for face, head top, toes and heels.
  std::vector<float> halpe(static_cast<size_t>(kHalpeKeypoints) * V, 0.0f);  // (26, V)
  auto use_ring = [&](int k, int joint) {
    for (int m = 0; m < ring_size[joint]; ++m)
      halpe[static_cast<size_t>(k) * V + ring_of[joint] + m] = 1.0f / ring_size[joint];
  };
  auto use_nearest = [&](int k, Vec3 target, std::initializer_list<Part> parts) {
    std::vector<std::pair<double, int>> cand;
    for (int v = 0; v < V; ++v)
      if (std::find(parts.begin(), parts.end(), B.info[v].part) != parts.end()) {
        const Vec3 e = B.verts[v] - target;
        cand.push_back({dot(e, e), v});
      }
    std::partial_sort(cand.begin(), cand.begin() + 4, cand.end());
    double total = 0;
    for (int i = 0; i < 4; ++i) total += 1.0 / (std::sqrt(cand[i].first) + 1e-3);
    for (int i = 0; i < 4; ++i)
      halpe[static_cast<size_t>(k) * V + cand[i].second] =
          static_cast<float>((1.0 / (std::sqrt(cand[i].first) + 1e-3)) / total);
  };
  use_nearest(0, {0, 0.27, 0.11}, {Part::Head});
  use_nearest(1, {0.032, 0.30, 0.10}, {Part::Head});
  use_nearest(2, {-0.032, 0.30, 0.10}, {Part::Head});
  use_nearest(3, {0.08, 0.29, 0.0}, {Part::Head});
  use_nearest(4, {-0.08, 0.29, 0.0}, {Part::Head});
  const int ring_joint[] = {16, 17, 18, 19, 20, 21, 1, 2, 4, 5, 7, 8};  // Halpe 5..16
  for (int i = 0; i < 12; ++i) use_ring(5 + i, ring_joint[i]);
  use_nearest(17, {0, 0.40, 0.01}, {Part::Head});
  use_ring(18, 12);
  use_ring(19, 0);
  for (int side : {1, -1}) {
    const double sx = side;
    const int off = side > 0 ? 0 : 1;
    use_nearest(20 + off, {sx * 0.11, -1.295, 0.17}, {Part::Foot});
    use_nearest(22 + off, {sx * 0.165, -1.295, 0.13}, {Part::Foot});
    use_nearest(24 + off, {sx * 0.08, -1.30, -0.13}, {Part::Foot});
  }

  // ---- Assemble the arrays in SMPL-X layout.
  SyntheticBody out;
  std::vector<float> vt(static_cast<size_t>(V) * 3);  // v_template: (V, 3)
  for (int v = 0; v < V; ++v) {
    vt[v * 3] = static_cast<float>(B.verts[v].x);
    vt[v * 3 + 1] = static_cast<float>(B.verts[v].y);
    vt[v * 3 + 2] = static_cast<float>(B.verts[v].z);
  }
  std::vector<int64_t> f64(B.faces.size() * 3);  // f: (F, 3)
  for (size_t f = 0; f < B.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) f64[f * 3 + k] = B.faces[f][k];
  std::vector<int64_t> kin(2 * NJ);  // kintree_table: (2, J)
  for (int j = 0; j < NJ; ++j) kin[j] = kSmplxParents[j], kin[NJ + j] = j;
  std::vector<float> posedirs(static_cast<size_t>(V) * 3 * 9 * (NJ - 1), 0.0f);  // posedirs: (V, 3, 486)
  std::vector<float> pca(45 * 45, 0.0f);                                         // hands_components: (45, 45) identity
  for (int i = 0; i < 45; ++i) pca[i * 45 + i] = 1;
  const std::vector<float> hand_mean(45, 0.0f);  // hands_mean: (45,)
  const int64_t V64 = V, F64 = static_cast<int64_t>(B.faces.size());
  out.arrays["v_template"] = wf::NpyArray::from_float32(vt.data(), {V64, 3});
  out.arrays["f"] = wf::NpyArray::from_int64(f64.data(), {F64, 3});
  out.arrays["J_regressor"] = wf::NpyArray::from_float32(jreg.data(), {NJ, V64});
  out.arrays["kintree_table"] = wf::NpyArray::from_int64(kin.data(), {2, NJ});
  out.arrays["weights"] = wf::NpyArray::from_float32(weights.data(), {V64, NJ});
  out.arrays["posedirs"] = wf::NpyArray::from_float32(posedirs.data(), {V64, 3, 9 * (NJ - 1)});
  out.arrays["shapedirs"] = wf::NpyArray::from_float32(shapedirs.data(), {V64, 3, kCols});
  out.arrays["hands_componentsl"] = wf::NpyArray::from_float32(pca.data(), {45, 45});
  out.arrays["hands_componentsr"] = wf::NpyArray::from_float32(pca.data(), {45, 45});
  out.arrays["hands_meanl"] = wf::NpyArray::from_float32(hand_mean.data(), {45});
  out.arrays["hands_meanr"] = wf::NpyArray::from_float32(hand_mean.data(), {45});
  out.halpe_regressor = SparseRows::from_dense(halpe.data(), kHalpeKeypoints, V);
  return out;
}

const BodyModel& default_body_model() {
  static const BodyModel model = [] {
    BodyModel m = body_model_from_arrays(make_synthetic_body().arrays, "synthetic");
    m.source = "synthetic";
    return m;
  }();
  return model;
}

const KeypointPlan& default_halpe_plan() {
  static const KeypointPlan plan = make_keypoint_plan(default_body_model(), make_synthetic_body().halpe_regressor);
  return plan;
}

void write_synthetic_body(const std::string& npz_path, const std::string& halpe_npy) {
  const SyntheticBody body = make_synthetic_body();
  wf::write_npz(npz_path, body.arrays, /*compress=*/true);
  if (!halpe_npy.empty()) {
    const std::vector<float> dense = body.halpe_regressor.to_dense();
    wf::write_npy(halpe_npy,
                  wf::NpyArray::from_float32(dense.data(), {body.halpe_regressor.rows, body.halpe_regressor.cols}));
  }
}

}  // namespace stacom::body
