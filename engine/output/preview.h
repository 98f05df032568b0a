// engine/output/preview.h — preview.png: a contact sheet of six key frames of a generated sequence
// (t = 0, 20, 40, 60, 80, 100 as in the paper's figures), drawn by the software rasteriser with one camera
// shared by all panels (so the motion shows as movement across the sheet), a ground grid and frame labels.
// The object is drawn in kObjectColour and the people in person_colour(p), the palette of scene.glb.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/output/rasterise.h"

namespace stacom::output {

// The key frames for a sequence of T frames: {0, 20, 40, 60, 80, 100}, each clamped to T − 1; above 128 frames
// (a long trajectory) six frames spread evenly from 0 to T − 1 (rounded).
std::vector<int64_t> preview_key_frames(int64_t frames);

// One panel: the frame it shows (for its label) and the world-space meshes at that frame.
struct PreviewPanel {
  int64_t frame = 0;
  std::vector<DrawMesh> meshes;
};

struct PreviewOptions {
  int panel_width = 400;
  int panel_height = 300;
  int columns = 3;              // 6 panels → 3 × 2
  bool labels = true;           // "t = 20" in each panel's corner
  double azimuth_degrees = 30;  // camera direction, see camera_framing_box
  double elevation_degrees = 20;
  double fov_y_degrees = 35;
  RenderStyle style;  // the grid is centred under the scene automatically
};

// Renders the panels left to right, top to bottom, with one camera framing every panel's geometry.
// Throws std::invalid_argument for no panels, sizes outside 16..4096 pixels, or a bad mesh.
Image render_contact_sheet(const std::vector<PreviewPanel>& panels, const PreviewOptions& options = {});
// render_contact_sheet, encoded as PNG and written atomically.
void write_preview_png(const std::string& path, const std::vector<PreviewPanel>& panels,
                       const PreviewOptions& options = {});

}  // namespace stacom::output
