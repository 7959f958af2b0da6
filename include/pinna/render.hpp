// pinna — preview pictures.
//
// Consumes a Mesh (mm, model axes); produces PNG bytes rendered offscreen
// with Mesa's OSMesa (llvmpipe): orthographic, the model framed to fill most
// of the picture, skin shading with a key and a fill light, each vertex
// darkened by the share of the sky it cannot see past the model (ambient
// occlusion from 128 directions, so hollows read as hollows), 2x
// supersampled.
#pragma once

#include <string>
#include <vector>

#include "pinna/mesh.hpp"

namespace pinna {

enum class View { Lateral, Medial, Front, Top, ThreeQuarter, Back };

constexpr int kMinRenderSize = 16, kMaxRenderSize = 4096;  // pixels, per side

struct RenderOptions {
  View view = View::Lateral;
  // The views are named for a right ear (standing out toward -y). For a left
  // ear (toward +y) lateral, medial, three-quarter and back look from the
  // other side of the head plane, so each shows the same side of the ear.
  bool leftEar = false;
  int width = 800, height = 800;  // pixels, 16 to 4096
  int threads = 0;  // for the shading of hollows; 0 = one per core; the picture is the same
};

/// Parses "lateral", "medial", "front", "top", "three-quarter" or "back" (from
/// behind the ear and outside the head, to see the back of the pinna).
bool viewFromName(const std::string& name, View& view);

/// An RGB picture, rows top to bottom.
struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
};

/// Renders `mesh`. False (with `error`) on failure.
bool renderImage(const Mesh& mesh, const RenderOptions& opts, Image& out, std::string& error);

/// PNG bytes of `img`.
bool encodePng(const Image& img, std::string& png, std::string& error);

/// renderImage then encodePng.
bool renderPng(const Mesh& mesh, const RenderOptions& opts, std::string& png, std::string& error);

/// The cells in a grid of `columns`, row by row, each labelled top left (an
/// empty label draws none). Cells smaller than the largest are padded.
Image contactSheet(const std::vector<Image>& cells, const std::vector<std::string>& labels, int columns);

}  // namespace pinna
