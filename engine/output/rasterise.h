// engine/output/rasterise.h — a small software rasteriser for preview images: a perspective camera, a
// z-buffer, flat shading with one directional light plus ambient, and a ground plane y = 0 with a grid.
//
// It draws plain triangle meshes given in world coordinates (metres, Y up) with one colour each, into a
// rectangle (a panel) of an RGB image. Triangles are two-sided (captured object meshes are not closed and
// their winding is not trusted); triangles crossing the camera's near plane are clipped against it.
// Single-threaded and deterministic: the same input gives the same pixels on any machine with IEEE doubles.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "engine/output/palette.h"

namespace stacom::output {

// 8-bit RGB image, rows top to bottom. rgb: (height, width, 3)
struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;

  Image() = default;
  Image(int w, int h) : width(w), height(h), rgb(size_t(w) * size_t(h) * 3, 0) {}
  uint8_t* pixel(int x, int y) { return &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3]; }
  const uint8_t* pixel(int x, int y) const { return &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3]; }
};

// A triangle mesh in world coordinates with one colour.
struct DrawMesh {
  std::vector<float> vertices;      // vertices: (V, 3) world metres
  std::vector<uint32_t> triangles;  // triangles: (F, 3)
  Rgb colour = {0.7f, 0.7f, 0.7f};  // in [0, 1]
};

struct Camera {
  std::array<double, 3> eye = {0, 1.5, 4};
  std::array<double, 3> target = {0, 1, 0};
  std::array<double, 3> up = {0, 1, 0};
  double fov_y_degrees = 35;    // vertical field of view
  double near_distance = 0.05;  // metres in front of the eye; nearer geometry is clipped away
};

// How a view looks, apart from the geometry.
struct RenderStyle {
  std::array<double, 3> light_towards = {0.35, 1.0, 0.55};  // direction towards the light (normalised on use)
  double ambient = 0.35;                                    // shade = ambient + (1 − ambient)·max(0, n·l)
  Rgb background_top = {0.96f, 0.96f, 0.96f};               // neutral greys, so the palette's hues stand out
  Rgb background_bottom = {0.86f, 0.86f, 0.86f};
  Rgb ground = {0.80f, 0.80f, 0.80f};
  Rgb grid_line = {0.58f, 0.58f, 0.58f};
  double grid_spacing = 0.5;                   // metres between grid lines
  double grid_half_extent = 4.0;               // the ground is drawn within this distance (x and z) of grid_centre
  std::array<double, 2> grid_centre = {0, 0};  // (x, z)
};

// Chooses a camera looking at the centre of the axis-aligned box [lo, hi] from the given azimuth (about
// +Y, from +Z towards +X) and elevation, just far enough that all 8 corners of the box fall inside the view
// (5 % margin) for the given aspect ratio (width / height).
Camera camera_framing_box(const std::array<double, 3>& lo, const std::array<double, 3>& hi, double aspect,
                          double azimuth_degrees = 30, double elevation_degrees = 20, double fov_y_degrees = 35);

// Draws the background, the ground grid and then the meshes into the panel [x0, x0 + width) × [y0, y0 +
// height) of `image`. Throws std::invalid_argument for a panel outside the image, a non-finite vertex or an
// out-of-range triangle index (naming the mesh).
void render_view(const std::vector<DrawMesh>& meshes, const Camera& camera, const RenderStyle& style, Image& image,
                 int x0, int y0, int width, int height);

}  // namespace stacom::output
