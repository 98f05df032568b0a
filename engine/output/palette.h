// engine/output/palette.h — the colours shared by scene.glb and preview.png, so that the same person
// has the same colour in both. Linear RGB in [0, 1]. Each colour has one clearly dominant channel
// (object green, person 0 red-orange, person 1 blue), which keeps them apart after flat shading.
#pragma once

#include <array>
#include <cstddef>

namespace stacom::output {

using Rgb = std::array<float, 3>;

inline constexpr Rgb kObjectColour = {0.20f, 0.68f, 0.24f};
inline constexpr std::array<Rgb, 2> kPersonColours = {{{0.86f, 0.36f, 0.18f}, {0.20f, 0.40f, 0.86f}}};

// The colour of person p (the palette repeats beyond two people).
inline Rgb person_colour(int p) { return kPersonColours[static_cast<size_t>(p) % kPersonColours.size()]; }

}  // namespace stacom::output
