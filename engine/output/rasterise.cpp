// engine/output/rasterise.cpp — see rasterise.h.
//
// Pipeline per triangle: world → camera coordinates (x right, y up, z forward), clip against z = near
// (Sutherland–Hodgman on one plane: a triangle becomes 0, 1 or 2 triangles), perspective projection to
// pixels, then edge functions at pixel centres over the triangle's bounding box. Depth test on 1/z, which
// is affine in screen space, so interpolating it with screen-space barycentrics is exact. The ground is
// ray-cast per pixel first and writes its own 1/z, so meshes below y = 0 are hidden by it.
#include "engine/output/rasterise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace stacom::output {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 normalised(const Vec3& a) {
  const double n = std::sqrt(dot(a, a));
  return n > 0 ? Vec3{a[0] / n, a[1] / n, a[2] / n} : Vec3{0, 0, 0};
}

uint8_t to_byte(double v) { return uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); }

// The camera's basis and the pinhole projection for one panel.
struct View {
  Vec3 eye, right, up, forward;
  double focal;   // pixels per unit of x/z at depth 1
  double cx, cy;  // panel centre in image pixels
  double near_distance;

  Vec3 to_camera(const Vec3& p) const {
    const Vec3 d = sub(p, eye);
    return {dot(d, right), dot(d, up), dot(d, forward)};
  }
};

// A clipped vertex: camera coordinates.
struct ClipVertex {
  double x, y, z;
};

// Rasterises one camera-space triangle (z ≥ near everywhere) with a constant colour.
void fill_triangle(const View& view, const ClipVertex& a, const ClipVertex& b, const ClipVertex& c,
                   const uint8_t colour[3], Image& image, std::vector<double>& inverse_depth, int x0, int y0, int width,
                   int height) {
  // Screen positions (pixel units, y down) and 1/z of the three corners.
  const double iz[3] = {1.0 / a.z, 1.0 / b.z, 1.0 / c.z};
  const double sx[3] = {view.cx + view.focal * a.x * iz[0], view.cx + view.focal * b.x * iz[1],
                        view.cx + view.focal * c.x * iz[2]};
  const double sy[3] = {view.cy - view.focal * a.y * iz[0], view.cy - view.focal * b.y * iz[1],
                        view.cy - view.focal * c.y * iz[2]};
  const double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
  if (!(std::fabs(area) > 1e-12) || !std::isfinite(area)) return;  // degenerate on screen, or overflowed
  // Bounding box within the panel; clamped as doubles first, since a corner just past the near plane can
  // project far beyond the range of int.
  auto clamp_x = [&](double x) { return int(std::clamp(x, double(x0), double(x0 + width - 1))); };
  auto clamp_y = [&](double y) { return int(std::clamp(y, double(y0), double(y0 + height - 1))); };
  const int min_x = clamp_x(std::floor(std::min({sx[0], sx[1], sx[2]})));
  const int max_x = clamp_x(std::ceil(std::max({sx[0], sx[1], sx[2]})));
  const int min_y = clamp_y(std::floor(std::min({sy[0], sy[1], sy[2]})));
  const int max_y = clamp_y(std::ceil(std::max({sy[0], sy[1], sy[2]})));
  if (std::min({sx[0], sx[1], sx[2]}) > x0 + width || std::max({sx[0], sx[1], sx[2]}) < x0 ||
      std::min({sy[0], sy[1], sy[2]}) > y0 + height || std::max({sy[0], sy[1], sy[2]}) < y0)
    return;  // entirely outside the panel
  const double inv_area = 1.0 / area;
  for (int py = min_y; py <= max_y; ++py) {
    const double qy = py + 0.5;
    for (int px = min_x; px <= max_x; ++px) {
      const double qx = px + 0.5;
      // Barycentric weights from the edge functions; either winding is accepted (two-sided).
      const double w0 = ((sx[1] - qx) * (sy[2] - qy) - (sx[2] - qx) * (sy[1] - qy)) * inv_area;
      const double w1 = ((sx[2] - qx) * (sy[0] - qy) - (sx[0] - qx) * (sy[2] - qy)) * inv_area;
      const double w2 = 1.0 - w0 - w1;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const double depth = w0 * iz[0] + w1 * iz[1] + w2 * iz[2];  // 1/z: larger is nearer
      double& stored = inverse_depth[size_t(py - y0) * size_t(width) + size_t(px - x0)];
      if (depth <= stored) continue;
      stored = depth;
      uint8_t* out = image.pixel(px, py);
      out[0] = colour[0];
      out[1] = colour[1];
      out[2] = colour[2];
    }
  }
}

void check_meshes(const std::vector<DrawMesh>& meshes) {
  for (size_t m = 0; m < meshes.size(); ++m) {
    const auto& mesh = meshes[m];
    const std::string who = "render_view: mesh " + std::to_string(m) + ": ";
    if (mesh.vertices.size() % 3 != 0) throw std::invalid_argument(who + "vertices: expected (V, 3)");
    if (mesh.triangles.size() % 3 != 0) throw std::invalid_argument(who + "triangles: expected (F, 3)");
    for (float v : mesh.vertices)
      if (!std::isfinite(v)) throw std::invalid_argument(who + "vertices: holds a NaN or an infinity");
    const size_t vertex_count = mesh.vertices.size() / 3;
    for (uint32_t i : mesh.triangles)
      if (i >= vertex_count)
        throw std::invalid_argument(who + "triangles: index " + std::to_string(i) + " out of range for " +
                                    std::to_string(vertex_count) + " vertices");
    for (float c : mesh.colour)
      if (!(c >= 0.f && c <= 1.f)) throw std::invalid_argument(who + "colour: expected components in [0, 1]");
  }
}

}  // namespace

Camera camera_framing_box(const std::array<double, 3>& lo, const std::array<double, 3>& hi, double aspect,
                          double azimuth_degrees, double elevation_degrees, double fov_y_degrees) {
  constexpr double kDegree = 3.14159265358979323846 / 180.0;
  Camera camera;
  camera.fov_y_degrees = fov_y_degrees;
  camera.target = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  const double az = azimuth_degrees * kDegree, el = elevation_degrees * kDegree;
  const Vec3 towards_eye = {std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el)};
  // The camera's basis for this direction (as render_view builds it), to fit the box's corners.
  const Vec3 forward = {-towards_eye[0], -towards_eye[1], -towards_eye[2]};
  const Vec3 right = normalised(cross(forward, camera.up));
  const Vec3 up = cross(right, forward);
  // Each corner c (relative to the target) sits at depth distance + forward·c; it is inside the view, with
  // a 5 % margin, when |right·c| ≤ 0.95·tan(fov_x/2)·depth and |up·c| ≤ 0.95·tan(fov_y/2)·depth.
  const double tan_y = 0.95 * std::tan(0.5 * fov_y_degrees * kDegree), tan_x = tan_y * aspect;
  const double half_diagonal = 0.5 * std::sqrt(dot(sub(hi, lo), sub(hi, lo)));
  double distance = std::max(0.5, half_diagonal) * 1.01;  // never inside the box
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 c = {(corner & 1 ? hi[0] : lo[0]) - camera.target[0], (corner & 2 ? hi[1] : lo[1]) - camera.target[1],
                    (corner & 4 ? hi[2] : lo[2]) - camera.target[2]};
    distance = std::max(distance, std::fabs(dot(right, c)) / tan_x - dot(forward, c));
    distance = std::max(distance, std::fabs(dot(up, c)) / tan_y - dot(forward, c));
  }
  for (int i = 0; i < 3; ++i) camera.eye[i] = camera.target[i] + distance * towards_eye[i];
  camera.near_distance = std::max(0.01, 0.01 * distance);
  return camera;
}

void render_view(const std::vector<DrawMesh>& meshes, const Camera& camera, const RenderStyle& style, Image& image,
                 int x0, int y0, int width, int height) {
  if (width <= 0 || height <= 0 || x0 < 0 || y0 < 0 || x0 + width > image.width || y0 + height > image.height)
    throw std::invalid_argument("render_view: panel (" + std::to_string(x0) + ", " + std::to_string(y0) + ", " +
                                std::to_string(width) + " × " + std::to_string(height) + ") lies outside the " +
                                std::to_string(image.width) + " × " + std::to_string(image.height) + " image");
  check_meshes(meshes);
  constexpr double kDegree = 3.14159265358979323846 / 180.0;
  View view;
  view.eye = camera.eye;
  view.forward = normalised(sub(camera.target, camera.eye));
  view.right = normalised(cross(view.forward, camera.up));
  if (dot(view.right, view.right) == 0)
    throw std::invalid_argument("render_view: camera up is parallel to the view direction");
  view.up = cross(view.right, view.forward);
  view.focal = 0.5 * height / std::tan(0.5 * camera.fov_y_degrees * kDegree);
  view.cx = x0 + 0.5 * width;
  view.cy = y0 + 0.5 * height;
  view.near_distance = camera.near_distance;

  // inverse_depth: (height, width) 1/z of the nearest surface so far; 0 is infinitely far.
  std::vector<double> inverse_depth(size_t(width) * size_t(height), 0.0);

  // Background and ground, one ray per pixel centre: d = right·a + up·b + forward, so z_camera = t.
  for (int py = y0; py < y0 + height; ++py) {
    const double b = -(py + 0.5 - view.cy) / view.focal;
    const double shade = double(py - y0) / std::max(1, height - 1);
    for (int px = x0; px < x0 + width; ++px) {
      const double a = (px + 0.5 - view.cx) / view.focal;
      const Vec3 d = {view.right[0] * a + view.up[0] * b + view.forward[0],
                      view.right[1] * a + view.up[1] * b + view.forward[1],
                      view.right[2] * a + view.up[2] * b + view.forward[2]};
      uint8_t* out = image.pixel(px, py);
      Rgb colour;
      for (int c = 0; c < 3; ++c)
        colour[c] = float(style.background_top[c] + (style.background_bottom[c] - style.background_top[c]) * shade);
      const double t = d[1] != 0 ? -view.eye[1] / d[1] : -1.0;  // ray parameter at y = 0
      if (t > view.near_distance) {
        const double gx = view.eye[0] + t * d[0], gz = view.eye[2] + t * d[2];
        if (std::fabs(gx - style.grid_centre[0]) <= style.grid_half_extent &&
            std::fabs(gz - style.grid_centre[1]) <= style.grid_half_extent) {
          // Lines about one pixel wide at any distance: a pixel spans t/focal metres at depth t.
          const double half_width = 0.6 * t / view.focal;
          const double fx = std::fabs(gx - style.grid_spacing * std::round(gx / style.grid_spacing));
          const double fz = std::fabs(gz - style.grid_spacing * std::round(gz / style.grid_spacing));
          colour = (fx < half_width || fz < half_width) ? style.grid_line : style.ground;
          inverse_depth[size_t(py - y0) * size_t(width) + size_t(px - x0)] = 1.0 / t;
        }
      }
      for (int c = 0; c < 3; ++c) out[c] = to_byte(colour[c]);
    }
  }

  const Vec3 light = normalised(style.light_towards);
  for (const DrawMesh& mesh : meshes) {
    const auto& v = mesh.vertices;
    for (size_t f = 0; f + 2 < mesh.triangles.size(); f += 3) {
      Vec3 world[3];
      for (int k = 0; k < 3; ++k) {
        const size_t i = mesh.triangles[f + k];
        world[k] = {v[i * 3], v[i * 3 + 1], v[i * 3 + 2]};
      }
      // Flat shading, two-sided: the face normal turned towards the eye.
      Vec3 normal = normalised(cross(sub(world[1], world[0]), sub(world[2], world[0])));
      if (dot(normal, normal) == 0) continue;  // degenerate triangle
      const Vec3 centroid = {(world[0][0] + world[1][0] + world[2][0]) / 3,
                             (world[0][1] + world[1][1] + world[2][1]) / 3,
                             (world[0][2] + world[1][2] + world[2][2]) / 3};
      if (dot(normal, sub(view.eye, centroid)) < 0) normal = {-normal[0], -normal[1], -normal[2]};
      const double intensity = style.ambient + (1.0 - style.ambient) * std::max(0.0, dot(normal, light));
      const uint8_t colour[3] = {to_byte(mesh.colour[0] * intensity), to_byte(mesh.colour[1] * intensity),
                                 to_byte(mesh.colour[2] * intensity)};

      // Clip against the near plane z = near (keep z ≥ near).
      ClipVertex in[3], out[4];
      for (int k = 0; k < 3; ++k) {
        const Vec3 c = view.to_camera(world[k]);
        in[k] = {c[0], c[1], c[2]};
      }
      int count = 0;
      for (int k = 0; k < 3; ++k) {
        const ClipVertex& p = in[k];
        const ClipVertex& q = in[(k + 1) % 3];
        const bool p_in = p.z >= view.near_distance, q_in = q.z >= view.near_distance;
        if (p_in) out[count++] = p;
        if (p_in != q_in) {
          const double s = (view.near_distance - p.z) / (q.z - p.z);
          out[count++] = {p.x + s * (q.x - p.x), p.y + s * (q.y - p.y), view.near_distance};
        }
      }
      for (int k = 1; k + 1 < count; ++k)
        fill_triangle(view, out[0], out[k], out[k + 1], colour, image, inverse_depth, x0, y0, width, height);
    }
  }
}

}  // namespace stacom::output
