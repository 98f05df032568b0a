// engine/output/preview.cpp — see preview.h. Labels use stb_easy_font (Debian's libstb-dev), which turns
// text into axis-aligned quads that are filled here as rectangles.
#include "engine/output/preview.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <string>

#include <stb/stb_easy_font.h>

#include "engine/output/png.h"

namespace stacom::output {
namespace {

// Draws `text` with its top-left corner at (x, y), each font unit `scale` pixels, clipped to the panel.
void draw_label(Image& image, const std::string& text, int x, int y, int scale, int x0, int y0, int width, int height) {
  // stb_easy_font writes 4 vertices of 16 bytes (x, y, z floats + RGBA) per quad; ~270 bytes per char.
  std::vector<char> buffer(text.size() * 300 + 64);
  std::string mutable_text = text;
  const int quads = stb_easy_font_print(0.f, 0.f, mutable_text.data(), nullptr, buffer.data(), int(buffer.size()));
  for (int q = 0; q < quads; ++q) {
    const float* corner0 = reinterpret_cast<const float*>(buffer.data() + q * 64);
    const float* corner2 = reinterpret_cast<const float*>(buffer.data() + q * 64 + 32);
    const int left = x + int(std::lround(corner0[0] * scale)), top = y + int(std::lround(corner0[1] * scale));
    const int right = x + int(std::lround(corner2[0] * scale)), bottom = y + int(std::lround(corner2[1] * scale));
    for (int py = std::max(top, y0); py < std::min(bottom, y0 + height); ++py)
      for (int px = std::max(left, x0); px < std::min(right, x0 + width); ++px) {
        uint8_t* out = image.pixel(px, py);
        out[0] = out[1] = out[2] = 40;  // dark neutral grey: never mistaken for a palette colour
      }
  }
}

}  // namespace

std::vector<int64_t> preview_key_frames(int64_t frames) {
  if (frames < 1) throw std::invalid_argument("preview_key_frames: expected T ≥ 1, got " + std::to_string(frames));
  std::vector<int64_t> out;
  if (frames > 128) {  // a long trajectory: spread over its whole length
    for (int64_t i = 0; i < 6; ++i) out.push_back((i * (frames - 1) + 2) / 5);
    return out;
  }
  for (int64_t t : {0, 20, 40, 60, 80, 100}) out.push_back(std::min(t, frames - 1));
  return out;
}

Image render_contact_sheet(const std::vector<PreviewPanel>& panels, const PreviewOptions& options) {
  if (panels.empty()) throw std::invalid_argument("preview.png: no panels to draw");
  if (options.panel_width < 16 || options.panel_width > 4096 || options.panel_height < 16 ||
      options.panel_height > 4096)
    throw std::invalid_argument("preview.png: panel size " + std::to_string(options.panel_width) + " × " +
                                std::to_string(options.panel_height) + " outside 16..4096 pixels");
  if (options.columns < 1) throw std::invalid_argument("preview.png: columns must be ≥ 1");
  const int columns = std::min<int>(options.columns, int(panels.size()));
  const int rows = int((panels.size() + size_t(columns) - 1) / size_t(columns));
  if (int64_t(columns) * options.panel_width > 16384 || int64_t(rows) * options.panel_height > 16384)
    throw std::invalid_argument("preview.png: the sheet would exceed 16384 pixels on a side");

  // One camera for all panels: frame the union of every panel's geometry (and the ground under it).
  std::array<double, 3> lo = {std::numeric_limits<double>::infinity(), 0.0, std::numeric_limits<double>::infinity()};
  std::array<double, 3> hi = {-std::numeric_limits<double>::infinity(), 0.0, -std::numeric_limits<double>::infinity()};
  bool any_vertex = false;
  for (const auto& panel : panels)
    for (const auto& mesh : panel.meshes)
      for (size_t i = 0; i + 2 < mesh.vertices.size(); i += 3)
        for (int c = 0; c < 3; ++c) {
          const double v = mesh.vertices[i + size_t(c)];
          if (!std::isfinite(v)) throw std::invalid_argument("preview.png: a mesh vertex is NaN or infinite");
          lo[size_t(c)] = std::min(lo[size_t(c)], v);
          hi[size_t(c)] = std::max(hi[size_t(c)], v);
          any_vertex = true;
        }
  if (!any_vertex) {  // nothing to show but the ground: a default view of the origin
    lo = {-1, 0, -1};
    hi = {1, 1.8, 1};
  }
  const Camera camera = camera_framing_box(lo, hi, double(options.panel_width) / options.panel_height,
                                           options.azimuth_degrees, options.elevation_degrees, options.fov_y_degrees);
  RenderStyle style = options.style;
  style.grid_centre = {std::round((lo[0] + hi[0]) / 2), std::round((lo[2] + hi[2]) / 2)};
  style.grid_half_extent = std::max(style.grid_half_extent, 0.5 * std::max(hi[0] - lo[0], hi[2] - lo[2]) + 2.0);

  Image sheet(columns * options.panel_width, rows * options.panel_height);
  std::fill(sheet.rgb.begin(), sheet.rgb.end(), uint8_t(255));
  // Panels write disjoint rectangles and each is drawn by one thread: the same pixels for any thread count.
  const int panel_count = int(panels.size());
  // An exception must not leave an OpenMP region: each panel keeps its own and the first is rethrown.
  std::vector<std::exception_ptr> errors(static_cast<size_t>(panel_count));
#pragma omp parallel for schedule(static)
  for (int i = 0; i < panel_count; ++i) {
    try {
      const int x0 = (i % columns) * options.panel_width, y0 = (i / columns) * options.panel_height;
      render_view(panels[size_t(i)].meshes, camera, style, sheet, x0, y0, options.panel_width, options.panel_height);
      if (options.labels) {
        const int scale = std::max(1, options.panel_height / 150);
        draw_label(sheet, "t = " + std::to_string(panels[size_t(i)].frame), x0 + 4 * scale, y0 + 3 * scale, scale, x0,
                   y0, options.panel_width, options.panel_height);
      }
    } catch (...) {
      errors[size_t(i)] = std::current_exception();
    }
  }
  for (size_t i = 0; i < errors.size(); ++i) {
    if (!errors[i]) continue;
    try {
      std::rethrow_exception(errors[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("preview.png: panel " + std::to_string(i) + ": " + e.what());
    }
  }
  // A one-pixel white border between panels.
  for (int c = 1; c < columns; ++c)
    for (int y = 0; y < sheet.height; ++y) std::fill_n(sheet.pixel(c * options.panel_width, y), 3, uint8_t(255));
  for (int r = 1; r < rows; ++r)
    std::fill_n(sheet.pixel(0, r * options.panel_height), size_t(sheet.width) * 3, uint8_t(255));
  return sheet;
}

void write_preview_png(const std::string& path, const std::vector<PreviewPanel>& panels,
                       const PreviewOptions& options) {
  write_png(path, render_contact_sheet(panels, options));
}

}  // namespace stacom::output
