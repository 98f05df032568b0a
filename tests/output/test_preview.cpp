// tests/output/test_preview.cpp — the software rasteriser (coverage, shading, depth order, near-plane
// clipping, ground grid), PNG encoding decoded back with stb_image, and preview.png's contact sheet: six
// panels, each showing the object green and both people in their colours, the object moving across them.
#include <doctest/doctest.h>

#include <omp.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC
#include <stb/stb_image.h>

#include "engine/output/palette.h"
#include "engine/output/png.h"
#include "engine/output/preview.h"
#include "engine/output/rasterise.h"
#include "tests/output/synthetic_scene.h"
#include "tests/test_support.h"

using namespace stacom;

namespace {

struct Decoded {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // rgb: (height, width, 3)
};

Decoded decode_png(const std::vector<uint8_t>& bytes) {
  Decoded out;
  int channels = 0;
  uint8_t* data = stbi_load_from_memory(bytes.data(), int(bytes.size()), &out.width, &out.height, &channels, 3);
  REQUIRE_MESSAGE(data != nullptr, "stb_image could not decode the PNG");
  out.rgb.assign(data, data + size_t(out.width) * size_t(out.height) * 3);
  stbi_image_free(data);
  return out;
}

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

enum class Hue { none, green, red, blue };
// Which palette colour a shaded pixel shows: the channel that dominates by a clear margin.
Hue classify(const uint8_t* p) {
  const int r = p[0], g = p[1], b = p[2], margin = 30;
  if (g > r + margin && g > b + margin) return Hue::green;
  if (r > g + margin && r > b + margin) return Hue::red;
  if (b > r + margin && b > g + margin) return Hue::blue;
  return Hue::none;
}

// A quad facing +z at depth z, spanning [x0, x1] × [y0, y1].
output::DrawMesh quad(double x0, double x1, double y0, double y1, double z, output::Rgb colour) {
  output::DrawMesh m;
  m.vertices = {float(x0), float(y0), float(z), float(x1), float(y0), float(z),
                float(x1), float(y1), float(z), float(x0), float(y1), float(z)};
  m.triangles = {0, 1, 2, 0, 2, 3};
  m.colour = colour;
  return m;
}

output::Camera front_camera() {
  output::Camera c;
  c.eye = {0, 1, 5};
  c.target = {0, 1, 0};
  c.fov_y_degrees = 40;
  return c;
}

// The six key-frame panels of the synthetic scene.
std::vector<output::PreviewPanel> synthetic_panels(int64_t frames) {
  const auto synthetic = test::make_synthetic_scene(frames);
  std::vector<output::PreviewPanel> panels;
  for (int64_t t : output::preview_key_frames(frames)) {
    output::PreviewPanel panel;
    panel.frame = t;
    for (size_t p = 0; p < synthetic.scene.people.size(); ++p) {
      const auto& body = synthetic.scene.people[p];
      panel.meshes.push_back({test::skin_body(body, t), body.triangles, output::person_colour(int(p))});
    }
    panel.meshes.push_back({test::object_world_vertices(synthetic.scene.object, t), synthetic.scene.object.triangles,
                            output::kObjectColour});
    panels.push_back(std::move(panel));
  }
  return panels;
}

}  // namespace

TEST_CASE("key frames are 0, 20, ..., 100 clamped to the sequence; over a long one they spread to its end") {
  CHECK(output::preview_key_frames(128) == std::vector<int64_t>{0, 20, 40, 60, 80, 100});
  CHECK(output::preview_key_frames(156) == std::vector<int64_t>{0, 31, 62, 93, 124, 155});
  CHECK(output::preview_key_frames(1000) == std::vector<int64_t>{0, 200, 400, 599, 799, 999});
  CHECK(output::preview_key_frames(101) == std::vector<int64_t>{0, 20, 40, 60, 80, 100});
  CHECK(output::preview_key_frames(50) == std::vector<int64_t>{0, 20, 40, 49, 49, 49});
  CHECK(output::preview_key_frames(1) == std::vector<int64_t>{0, 0, 0, 0, 0, 0});
  CHECK_THROWS_AS(output::preview_key_frames(0), std::invalid_argument);
}

TEST_CASE("a facing quad covers its projected rectangle with the flat-shaded colour") {
  output::Image image(200, 150);
  output::RenderStyle style;
  style.light_towards = {0, 0, 1};  // straight at the quad: full intensity
  const output::Rgb colour = {0.8f, 0.2f, 0.1f};
  output::render_view({quad(-1, 1, 0.5, 1.5, 0, colour)}, front_camera(), style, image, 0, 0, 200, 150);
  // Projection by hand: focal = 75 / tan(20°); x = ±1 at depth 5 → 100 ± focal/5; y = 1 ± 0.5 → 75 ∓ focal/10.
  const double focal = 75.0 / std::tan(20.0 * 3.14159265358979 / 180.0);
  const int left = int(std::ceil(100 - focal / 5 - 0.5)), right = int(std::floor(100 + focal / 5 - 0.5));
  const int top = int(std::ceil(75 - focal / 10 - 0.5)), bottom = int(std::floor(75 + focal / 10 - 0.5));
  int inside_wrong = 0, outside_wrong = 0;
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 200; ++x) {
      const uint8_t* p = image.pixel(x, y);
      const bool is_quad = p[0] == 204 && p[1] == 51 && p[2] == 26;  // round(255·c·1.0)
      // One pixel of slack at the border, where pixel centres fall within rounding of the edges.
      if (x > left && x < right && y > top && y < bottom) inside_wrong += !is_quad;
      if (x < left - 1 || x > right + 1 || y < top - 1 || y > bottom + 1) outside_wrong += is_quad;
    }
  CHECK(inside_wrong == 0);
  CHECK(outside_wrong == 0);

  // Shading: light at 60° from the normal gives ambient + (1 − ambient)·cos 60°.
  style.light_towards = {0, std::sin(3.14159265358979 / 3), std::cos(3.14159265358979 / 3)};
  output::render_view({quad(-1, 1, 0.5, 1.5, 0, colour)}, front_camera(), style, image, 0, 0, 200, 150);
  const double intensity = style.ambient + (1 - style.ambient) * 0.5;
  const uint8_t* centre = image.pixel(100, 75);
  CHECK(int(centre[0]) == int(std::lround(0.8f * intensity * 255)));
  CHECK(int(centre[1]) == int(std::lround(0.2f * intensity * 255)));
}

TEST_CASE("the z-buffer keeps the nearest surface whatever the drawing order") {
  const output::Rgb red = {0.9f, 0.1f, 0.1f}, blue = {0.1f, 0.1f, 0.9f};
  const auto near_quad = quad(-0.5, 0.5, 0.5, 1.5, 1.0, red);
  const auto far_quad = quad(-1, 1, 0, 2, -1.0, blue);
  output::Image a(160, 120), b(160, 120);
  output::render_view({near_quad, far_quad}, front_camera(), {}, a, 0, 0, 160, 120);
  output::render_view({far_quad, near_quad}, front_camera(), {}, b, 0, 0, 160, 120);
  CHECK(a.rgb == b.rgb);
  CHECK(classify(a.pixel(80, 60)) == Hue::red);
  CHECK(classify(a.pixel(80 + 24, 60)) == Hue::blue);  // beside the near quad (±20.6 px), within the far one (±27.5 px)
}

TEST_CASE("triangles crossing the near plane are clipped, not dropped or smeared") {
  // A floor-like strip from behind the camera to far in front: only its visible part must be drawn.
  output::DrawMesh strip;
  strip.vertices = {-0.5f, 0.5f, 8.f, 0.5f, 0.5f, 8.f, 0.5f, 0.5f, -10.f, -0.5f, 0.5f, -10.f};
  strip.triangles = {0, 1, 2, 0, 2, 3};
  strip.colour = {0.1f, 0.8f, 0.1f};
  output::Image image(160, 120);
  output::render_view({strip}, front_camera(), {}, image, 0, 0, 160, 120);
  // The strip lies below the eye (y = 0.5 < 1): nothing of it may appear above the horizon row.
  int above = 0, below = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x)
      if (classify(image.pixel(x, y)) == Hue::green) ++(y < 60 ? above : below);
  CHECK(above == 0);
  CHECK(below > 500);
  // The bottom row right under the camera sees the strip (it passes under the eye).
  CHECK(classify(image.pixel(80, 119)) == Hue::green);
}

TEST_CASE("extreme but finite coordinates neither crash nor hide the rest of the scene") {
  output::DrawMesh huge;
  huge.vertices = {1e30f, 5.f, -1e30f, -1e30f, 5.f, -1e30f, 0.f, 5.f, 1e30f};  // a plane at y = 5, above the view
  huge.triangles = {0, 1, 2};
  huge.colour = {0.1f, 0.1f, 0.9f};
  output::Image image(160, 120);
  output::render_view({huge, quad(-0.5, 0.5, 0.5, 1.5, 1.0, {0.9f, 0.1f, 0.1f})}, front_camera(), {}, image, 0, 0, 160,
                      120);
  CHECK(classify(image.pixel(80, 60)) == Hue::red);
}

TEST_CASE("the ground shows grid lines and hides geometry below y = 0") {
  output::Image image(200, 150);
  output::Camera camera = front_camera();
  camera.eye = {0.2, 2.0, 5};
  output::RenderStyle style;
  // A quad entirely below the ground must be hidden by it.
  output::render_view({quad(-1, 1, -2, -0.5, 0, {0.9f, 0.1f, 0.1f})}, camera, style, image, 0, 0, 200, 150);
  int grid = 0, ground = 0, red = 0;
  const uint8_t line = uint8_t(std::lround(style.grid_line[0] * 255)),
                floor = uint8_t(std::lround(style.ground[0] * 255));
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 200; ++x) {
      const uint8_t* p = image.pixel(x, y);
      grid += p[0] == line && p[1] == line;
      ground += p[0] == floor && p[1] == floor;
      red += classify(p) == Hue::red;
    }
  CHECK(grid > 100);
  CHECK(ground > grid);
  CHECK(red == 0);
}

TEST_CASE("PNG encoding decodes back to the same pixels") {
  output::Image image(37, 23);  // odd sizes: rows are not a multiple of 4 bytes
  for (size_t i = 0; i < image.rgb.size(); ++i) image.rgb[i] = uint8_t((i * 131) % 251);
  const auto decoded = decode_png(output::encode_png(image));
  CHECK(decoded.width == 37);
  CHECK(decoded.height == 23);
  CHECK(decoded.rgb == image.rgb);
  CHECK_THROWS_AS(output::encode_png(output::Image()), std::invalid_argument);
}

TEST_CASE("preview.png: six panels, each with the object green and both people, the object moving") {
  const std::string dir = test::temp_dir("preview");
  const std::string path = dir + "/preview.png";
  const auto panels = synthetic_panels(101);
  output::write_preview_png(path, panels);
  const auto decoded = decode_png(read_bytes(path));
  const output::PreviewOptions options;
  REQUIRE(decoded.width == 3 * options.panel_width);
  REQUIRE(decoded.height == 2 * options.panel_height);

  std::vector<double> green_x;  // centroid of the object's pixels per panel
  for (int i = 0; i < 6; ++i) {
    const int x0 = (i % 3) * options.panel_width, y0 = (i / 3) * options.panel_height;
    int counts[4] = {0, 0, 0, 0};
    double sum_x = 0;
    for (int y = y0; y < y0 + options.panel_height; ++y)
      for (int x = x0; x < x0 + options.panel_width; ++x) {
        const Hue h = classify(&decoded.rgb[(size_t(y) * size_t(decoded.width) + size_t(x)) * 3]);
        ++counts[int(h)];
        if (h == Hue::green) sum_x += x - x0;
      }
    INFO("panel " << i << ": green " << counts[1] << ", red " << counts[2] << ", blue " << counts[3]);
    CHECK(counts[int(Hue::green)] >= 100);
    CHECK(counts[int(Hue::red)] >= 100);
    CHECK(counts[int(Hue::blue)] >= 100);
    green_x.push_back(sum_x / std::max(1, counts[int(Hue::green)]));
  }
  // The object advances 0.3 m along +x between key frames; +x points right on screen from this camera.
  for (int i = 1; i < 6; ++i) {
    INFO("panel " << i << ": object centroid x " << green_x[size_t(i)] << " after " << green_x[size_t(i) - 1]);
    CHECK(green_x[size_t(i)] > green_x[size_t(i) - 1] + 10);
  }
}

TEST_CASE("preview rendering gives the same bits with 1 and 2 threads") {
  const auto panels = synthetic_panels(101);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto one = output::render_contact_sheet(panels);
  omp_set_num_threads(2);
  const auto two = output::render_contact_sheet(panels);
  omp_set_num_threads(saved);
  CHECK(one.rgb == two.rgb);
}

TEST_CASE("bad preview input: a clear error and no file") {
  const std::string dir = test::temp_dir("preview_bad");
  auto panels = synthetic_panels(30);
  CHECK_THROWS_AS(output::write_preview_png(dir + "/preview.png", {}), std::invalid_argument);
  auto with_nan = panels;
  with_nan[3].meshes[1].vertices[5] = NAN;
  CHECK_THROWS_WITH_AS(output::write_preview_png(dir + "/preview.png", with_nan), doctest::Contains("NaN"),
                       std::invalid_argument);
  auto bad_index = panels;
  bad_index[2].meshes[0].triangles[4] = 1u << 30;
  CHECK_THROWS_WITH_AS(output::write_preview_png(dir + "/preview.png", bad_index),
                       doctest::Contains("panel 2: render_view: mesh 0: triangles"), std::invalid_argument);
  output::PreviewOptions tiny;
  tiny.panel_width = 4;
  CHECK_THROWS_AS(output::write_preview_png(dir + "/preview.png", panels, tiny), std::invalid_argument);
  CHECK(std::filesystem::is_empty(dir));
  CHECK_THROWS_AS(output::write_preview_png(dir + "/no_such_folder/preview.png", panels), std::runtime_error);
  CHECK(std::filesystem::is_empty(dir));
}
