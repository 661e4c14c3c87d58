#pragma once
// The WAM MLH12 paddle mixer as procedural geometry (docs/mixer.md, "Geometry"; seed section 6.1;
// NOTES.md section 5): a horizontal stainless-steel cylinder 220 mm x 350 mm with one central
// shaft carrying six paddles (four central, two at the ends). The seed publishes only the vessel;
// paddle size, angle, phasing and shaft diameter are parameters with documented defaults.
//
// Frame: the shaft axis is +x through the origin, the vessel spans x in [-L/2, L/2], gravity is
// -z. Positive rotation is right-handed about +x. At a paddle of angular position phi the radial
// direction is e_r = (0, cos phi, sin phi) and the direction of motion e_t = x e_r =
// (0, -sin phi, cos phi). A paddle is a radial arm from the shaft and a flat rectangular blade
// (chord `paddle_width`, radial height `paddle_height`, thickness) whose outer edge keeps
// `wall_clearance` from the vessel. The blade angle beta tilts the blade about e_r: its chord is
// c = cos(beta) x - sin(beta) e_t and its normal n = sin(beta) x + cos(beta) e_t, so the face that
// leads in positive rotation pushes powder along +x for beta > 0 (beta = 0: a flat scraper that
// pushes only tangentially; beta = 90 deg: a plate moving edgewise).
// Lengths in metres, angles in radians.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/engine/mesh.hpp"

namespace demcal {
class JsonNode;
}

namespace demcal::experiments {

struct MixerGeometry {
  /// Vessel inner radius [m]: 220 mm diameter (seed section 6.1).
  double vessel_radius = 0.110;
  /// Vessel inner length [m]: 350 mm (seed section 6.1).
  double vessel_length = 0.350;
  /// Shaft diameter [m]. Default 30 mm [choice: not published].
  double shaft_diameter = 0.030;
  /// Number of paddles: six, four central and two at the ends (seed section 6.1).
  int paddle_count = 6;
  /// Axial centres of the paddles [m], ascending; empty: the centres of paddle_count equal
  /// sections of the vessel (x_k = -L/2 + (k + 1/2) L / count; +-29.2, +-87.5, +-145.8 mm).
  std::vector<double> paddle_positions;
  /// Radial height of a blade [m]. Default 40 mm [choice].
  double paddle_height = 0.040;
  /// Chord of a blade [m]. Default 60 mm [choice]: at 45 deg a blade spans 46 mm along the axis,
  /// leaving 12 mm between neighbours on the 58.3 mm pitch.
  double paddle_width = 0.060;
  /// Blade thickness [m]. Default 5 mm [choice].
  double paddle_thickness = 0.005;
  /// Blade angles [rad], one per paddle; empty: +-blade_angle alternating from +blade_angle at the
  /// -x end, so the two end paddles push powder towards the centre (the pattern of paddle mixers
  /// that keep the ends from stagnating) and the central ones alternate.
  std::vector<double> blade_angles;
  /// Magnitude of the default blade angles [rad]. Default 45 deg [choice].
  double blade_angle = 0.7853981633974483;
  /// Angular positions of the paddles at t = 0 [rad], one per paddle; empty: k phase_step.
  std::vector<double> phases;
  /// Angle between consecutive paddles [rad]. Default 90 deg [choice].
  double phase_step = 1.5707963267948966;
  /// Gap between the blades and the vessel (cylinder and end walls) [m]. Default 5 mm [choice].
  double wall_clearance = 0.005;
  /// Arm cross-section: width along the axis and thickness along e_t [m]. Default 12 x 6 mm.
  double arm_width = 0.012;
  double arm_thickness = 0.006;
  /// Facets around the shaft. Default 32.
  int shaft_segments = 32;
};

/// One paddle as placed: axial centre [m], angular position at t = 0 [rad], blade angle [rad].
struct PaddlePlacement {
  double x = 0.0;
  double phase = 0.0;
  double angle = 0.0;
};

/// The paddles with the defaults resolved (positions, phases, angles).
std::vector<PaddlePlacement> paddle_layout(const MixerGeometry& g);

/// Half the axial extent of paddle k [m]: the blade's projection on the axis, (w |cos beta| + t
/// |sin beta|) / 2, or half the arm width if that is larger.
double paddle_half_extent(const MixerGeometry& g, double angle);

/// Radius of the blade's outer edge on its centre line [m]: the blade is flat, so its corners lie
/// farther from the axis than its centre line, by the tangential offset s = (w/2) |sin beta| +
/// (t/2) |cos beta|; the edge is placed at sqrt((R - clearance)^2 - s^2) so that the corners sweep
/// exactly the radius R - clearance.
double blade_edge_radius(const MixerGeometry& g, double angle);

/// InputError naming the field and its allowed range: positive finite sizes; shaft inside the
/// vessel; clearance in (0, R); 1 to 64 paddles; list lengths equal to paddle_count; positions
/// ascending; no two paddles overlapping along the axis (their swept slabs would intersect: they
/// would share the powder between them and the per-paddle observables would be ambiguous); every
/// paddle within the vessel less the end clearance; the blade's inner edge outside the shaft; blade
/// angles in (-90, 90) deg.
void validate(const MixerGeometry& g);

/// The shaft: a closed capped cylinder of shaft_diameter along x over [-L/2, L/2], outward
/// normals.
engine::TriangleMesh make_mixer_shaft(const MixerGeometry& g);
/// Paddle k at its t = 0 position: blade and arm, two overlapping closed solids with outward
/// normals. Validates first.
engine::TriangleMesh make_mixer_paddle(const MixerGeometry& g, int k);
/// Shaft and every paddle in one mesh (STL export).
engine::TriangleMesh make_mixer_agitator(const MixerGeometry& g);

/// Largest distance of a vertex from the x axis [m].
double swept_radius_x(const engine::TriangleMesh& mesh);

/// Reads a geometry object in millimetres and degrees: vessel_radius_mm, vessel_length_mm,
/// shaft_diameter_mm, paddle_count, paddle_positions_mm, paddle_height_mm, paddle_width_mm,
/// paddle_thickness_mm, blade_angles_deg, blade_angle_deg, phases_deg, phase_step_deg,
/// wall_clearance_mm, arm_width_mm, arm_thickness_mm, shaft_segments. Absent keys keep the
/// defaults; unknown keys are rejected; every InputError names the file and JSON path.
MixerGeometry mixer_geometry_from_json(const JsonNode& node);
nlohmann::json to_json(const MixerGeometry& g);

} // namespace demcal::experiments
