// pinna — CIPIC pinna measurements taken on a built surface.
//
// Consumes a closed mesh in model axes and mm (x forward, y toward the left
// of the head, z up; the head's surface is the plane y = 0) and the script's
// point landmarks; produces the ten CIPIC measures (population.hpp), each
// either measured or absent with the reason. Everything is measured on the
// mesh; landmarks only say where to look (the canal entrance).
//
// The pinna is the part of the surface more than 1 mm outside the head plane,
// on the side where the ear stands out (a right ear toward -y, a left toward
// +y: the side whose silhouette is the smaller, a block of the head being
// wider than the ear), seen in the lateral view (its x-z projection):
//   theta1, d5  the pinna axis runs from the landmark `axis_bottom` to
//               `axis_top` when the script has them (CIPIC draws it through
//               the concha), else along the silhouette's largest extent (its
//               diameter); theta1 is its angle from the vertical, positive
//               when the top leans back (-x); d5 the silhouette's extent
//               along it;
//   d6          the silhouette's extent across that axis;
//   theta2, d8  in the horizontal section through the landmark
//               `canal_entrance` (its height and its x): the rim line is
//               the outer supporting line of the pinna's part of the
//               section (more than kOutside out) that spans the canal
//               (touching the helix behind and the tragus in front);
//               theta2 is its angle to the head plane, d8 the depth below it
//               of the deepest floor seen straight in from it between those
//               two touching points; through the canal, the floor is the
//               entrance's level (the landmark's, where the surface closes
//               round it there, else the head plane's; grammar/README.md).
// The concha's measures are found on the relief (the outermost surface seen
// from the side, less a fitted plane) along straight profiles:
//   d7          across the notch on the line from the landmark
//               `incisure_back` to `incisure_front`, its width half-way down
//               from its lower rim to its floor (the incisure's floor, read
//               no lower than the head plane: a hole the line crosses is not
//               the notch);
//   d1, d2, d4  up the pinna axis from the canal: the crus of the helix, the
//               inferior crus and the helix rim above the fossa; d1 from the
//               crus of the helix down to the incisure's floor, d2 from the
//               inferior crus to the crus, d4 from the rim to the inferior
//               crus;
//   d3          the cavum's width across the axis, from the crest of its
//               posterior wall (the bowl's edge seen from the side) forward
//               to the ear-canal entrance, over the middle half of its
//               height (the crus of the helix to the incisure's floor).
// grammar/README.md (Measurements) gives the details.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>

#include "pinna/mesh.hpp"
#include "pinna/population.hpp"

namespace pinna {

struct Measurement {
  std::array<std::optional<double>, kMeasureCount> value;  // mm or degrees, in kMeasureNames order
  std::array<std::string, kMeasureCount> why;              // for an absent value: why
  bool right = true;                                       // which ear the surface is
};

/// Which side of the head plane the ear stands out on: the side whose
/// silhouette (the points more than 1 mm out of the plane, in x-z) has the
/// smaller convex hull, a block of the head being wider than the ear; a
/// surface out on one side only is all pinna (`OneSide`, with `right` said
/// by that side), and one out on neither is `None`.
struct EarSide {
  enum Kind { None, OneSide, BothSides } kind = None;
  bool right = true;  // the ear stands out toward -y
};
EarSide earSide(const Mesh& mesh);

/// Measures `mesh`; false (with `error`) when it has no pinna outside the
/// head plane. `landmarks` are the script's point landmarks in mm.
bool measurePinna(const Mesh& mesh, const std::map<std::string, Vec3>& landmarks, Measurement& out,
                  std::string& error);

/// {"d1": ..., ..., "theta2": ...}: exactly the ten keys, null when absent.
std::string measurementJson(const Measurement& m);

}  // namespace pinna
