#pragma once
// The FT4 rheometer's 48 mm twisted two-bladed impeller as a procedural triangle mesh
// (docs/ft4_blade.md). The geometry is the third-party CAD of the public LIGGGHTS FT4 model, not
// official Freeman geometry (NOTES.md section 4 [ext]).
//
// Frame: the rotation axis is +z through the origin and the blades' mid-plane is z = 0; blade 1
// lies along +x, blade 2 is blade 1 rotated by 180 degrees about z. At radius r the chord line
// lies on the cylinder of radius r's tangent plane (the plane x = r for blade 1) and is inclined
// at the face angle theta(r) to the horizontal. The two blades are one twisted strip through the
// axis (the hub bar), so the plate is a single closed solid; the optional shaft is a second closed
// solid (a capped cylinder) overlapping it. Lengths in metres, angles in radians.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/engine/mesh.hpp"

namespace demcal {
class JsonNode;
}

namespace demcal::experiments {

/// Twist sense of the blade. right: along the blade surface in the direction of positive rotation
/// about +z (anti-clockwise seen from above) the surface rises, as on a right-handed helix (a
/// right-hand screw thread). left: the mirror image of right in the mid-plane z = 0.
/// With right, the FT4 test stroke (anti-clockwise seen from above while descending) drives the
/// lower face forward, whose outward normal points forward and down: the blade pushes the powder
/// down (compacts). Clockwise while descending (conditioning) the upper face leads wherever the
/// blade is steeper than the helix, with its normal up: the blade slices.
enum class Handedness { right, left };

/// One node of the twist law: the face angle to the horizontal at a radius.
struct TwistPoint {
  double radius = 0.0; // [m]
  double angle = 0.0;  // [rad], in [0, pi/2)
};

/// The FT4 48 mm blade's twist table, NOTES.md section 4 [ext]: r = 6, 10, 14, 18, 22, 24 mm ->
/// 3, 15, 30, 47, 63, 65 degrees (62-66 deg at 22-24 mm in the notes; 63 and 65 chosen inside it).
std::vector<TwistPoint> ft4_default_twist();

/// Geometry of the two-bladed impeller. Defaults: the 48 mm FT4 blade, NOTES.md section 4 [ext].
struct BladeGeometry {
  /// Tip radius [m]. Default 0.024 (48 mm blade), NOTES.md section 4 [ext].
  double tip_radius = 0.024;
  /// Shaft radius [m]; the blades are swept from here to the tip. Default 0.0035, NOTES.md
  /// section 4 [ext].
  double shaft_radius = 0.0035;
  /// Plate thickness [m]. Default 0.0009, the middle of 0.8-1.0 mm, NOTES.md section 4 [ext].
  double thickness = 0.0009;
  /// Chord (width of the plate across its length) [m]. Default 0.010, the middle of 9-11 mm,
  /// NOTES.md section 4 [ext].
  double chord = 0.010;
  /// Twist law: nodes (radius, face angle) with strictly increasing radii, interpolated linearly
  /// (face_angle). Default ft4_default_twist(), NOTES.md section 4 [ext].
  std::vector<TwistPoint> twist = ft4_default_twist();
  /// Twist sense. Default right: the test stroke then compacts (NOTES.md section 4 [ext]).
  Handedness handedness = Handedness::right;
  /// Shaft: a capped cylinder of shaft_radius from the mid-plane z = 0 up to z = shaft_length [m].
  /// Default 0.09 [choice]: over a full 70 mm test stroke from the surface of the 80 mm bed the
  /// shaft must rise above the powder (more than 0.07; docs/ft4_blade.md). nullopt: no shaft.
  std::optional<double> shaft_length = 0.09;
  /// Equal radial intervals from the shaft to the tip, each further split at the twist table's
  /// radii (and the radius where the extrapolated law reaches 0), so the mesh follows the
  /// piecewise-linear law exactly at its nodes. Default 41: 0.5 mm stations from 3.5 mm, which
  /// hit every table radius and are about the smallest particle radius of the LIGGGHTS model
  /// (0.51 mm, NOTES.md section 4).
  int radial_segments = 41;
  /// Intervals across the chord on each face. Default 8 (1.25 mm); the twist makes a face cell
  /// bow by about (d theta/dr) dr dc / 4 = 0.01 mm, far below a particle's size.
  int chord_segments = 8;
  /// Two opposed blades, NOTES.md section 4 [ext]; the strip through the axis makes them one.
  static constexpr int blade_count = 2;
};

/// Largest accepted radial_segments and chord_segments.
inline constexpr int kMaxBladeSegments = 4096;

/// Throws InputError naming the field and its allowed range: tip_radius > 0; 0 < shaft_radius <
/// tip_radius; 0 < chord <= tip_radius; 0 < thickness < chord; a non-empty twist table with
/// radii >= 0 strictly increasing and angles in [0, 90) deg; shaft_length (when set) >
/// thickness / 2 (above the plate at the axis); segments in [1, kMaxBladeSegments]; all finite.
void validate(const BladeGeometry& g);

/// Face angle to the horizontal at radius r [rad]: linear interpolation between the twist nodes;
/// above the last node its angle; below the first node the first segment extended towards the
/// shaft and clamped to [0, first angle] (with the default table: 0 for r <= 5 mm, 1.5 deg at
/// 5.5 mm). A one-node table is constant. Requires a non-empty table.
double face_angle(const BladeGeometry& g, double r);

/// Vertical extent of the blade at its tip [m]: chord sin(theta) + thickness cos(theta) with
/// theta = face_angle(tip_radius) (the section is a chord x thickness rectangle tilted by theta).
/// The defaults give 9.44 mm; NOTES.md section 4 says about 9.7 mm.
double blade_tip_height(const BladeGeometry& g);

/// The impeller as a finalized mesh with outward normals (a solid body, positive volume): the
/// twisted plate (one closed solid through the axis) plus, when shaft_length is set, the shaft (a
/// second closed solid overlapping the plate). Every vertex is within tip_radius of the z axis
/// and the tip lies on that cylinder. Validates first.
engine::TriangleMesh make_ft4_blade(const BladeGeometry& g);

/// Largest distance of a vertex from the z axis [m] (the swept radius of a mesh spinning about z).
double blade_swept_radius(const engine::TriangleMesh& mesh);

/// Reads a blade object in millimetres and degrees: tip_radius_mm, shaft_radius_mm,
/// thickness_mm, chord_mm, twist ([[r_mm, angle_deg], ...]), handedness ("right" | "left"),
/// shaft_length_mm (0: no shaft), radial_segments, chord_segments; absent keys take the
/// defaults; unknown keys are rejected. path_prefix is the object's JSON path in its document
/// ("" for the root): every InputError names the path of the offending key and its allowed range.
BladeGeometry blade_from_json(const nlohmann::json& j, const std::string& path_prefix);
/// The same for a node of a larger document (messages carry its file and path).
BladeGeometry blade_from_json(const JsonNode& node);

} // namespace demcal::experiments
