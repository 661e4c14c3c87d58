#include "demcal/engine/scenario.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <unordered_map>

#include "demcal/engine/contact_laws.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::engine {

Random::Random(std::uint64_t seed) {
  for (auto& s : state_) { // splitmix64
    seed += 0x9e3779b97f4a7c15ULL;
    std::uint64_t z = seed;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    s = z ^ (z >> 31);
  }
}

std::uint64_t Random::next() { // xoshiro256**
  auto rotl = [](std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); };
  const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
  const std::uint64_t t = state_[1] << 17;
  state_[2] ^= state_[0];
  state_[3] ^= state_[1];
  state_[1] ^= state_[2];
  state_[0] ^= state_[3];
  state_[2] ^= t;
  state_[3] = rotl(state_[3], 45);
  return result;
}

double Random::uniform() {
  return static_cast<double>(next() >> 11) * 0x1.0p-53;
}

namespace {

Vec3 v3(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

Vec3 unit(const JsonNode& node, const std::string& key, Vec3 fallback) {
  if (!node.has(key)) return fallback;
  const Vec3 v = v3(node.vec3(key));
  if (!(norm(v) > 0.0)) node.child(key).fail("must be a non-zero vector");
  return normalized(v);
}

bool safe_name(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

struct Names {
  std::unordered_map<std::string, std::int32_t> index;
  std::int32_t get(const JsonNode& node, const std::string& key) const {
    const std::string n = node.string(key);
    auto it = index.find(n);
    if (it == index.end()) node.child(key).fail("unknown material \"" + n + "\"");
    return it->second;
  }
};

void read_materials(const JsonNode& root, SimulationSetup& st, Names& names) {
  for (const JsonNode& m : root.array("materials", 1)) {
    m.allow_keys({"name", "shear_modulus", "youngs_modulus", "poisson_ratio", "density", "rigid"});
    Material mat;
    mat.name = m.string("name");
    if (names.index.count(mat.name))
      m.child("name").fail("duplicate material name \"" + mat.name + "\"");
    mat.rigid = m.boolean("rigid", false);
    mat.poisson_ratio = m.number("poisson_ratio", {-1.0, 0.5, true, true});
    if (!mat.rigid) {
      if (m.has("shear_modulus") == m.has("youngs_modulus"))
        m.fail("give exactly one of \"shear_modulus\" or \"youngs_modulus\" [Pa]");
      mat.shear_modulus = m.has("shear_modulus") ? m.number("shear_modulus", Range::positive())
                                                 : m.number("youngs_modulus", Range::positive()) /
                                                       (2.0 * (1.0 + mat.poisson_ratio));
      mat.density = m.number("density", Range::positive());
    } else {
      if (m.has("shear_modulus") || m.has("youngs_modulus"))
        m.fail("a rigid material takes no modulus");
      mat.density = m.number("density", Range::positive(), 1.0);
    }
    names.index[mat.name] = static_cast<std::int32_t>(st.materials.size());
    st.materials.push_back(mat);
  }
}

/// EEPA parameters (docs/physics.md); only an "eepa" interaction may carry them.
void read_eepa(const JsonNode& n, Interaction& in) {
  const char* keys[] = {
      "plasticity_ratio", "overlap_exponent",   "adhesion_exponent",          "pull_off_force",
      "surface_energy",   "adhesion_stiffness", "tangential_stiffness_ratio", "loading_stiffness"};
  if (in.model != Eepa::name) {
    for (const char* k : keys)
      if (n.has(k))
        n.child(k).fail(std::string("\"") + k + "\" is an EEPA parameter; set \"model\": \"eepa\"");
    return;
  }
  EepaParameters& e = in.eepa;
  e.plasticity_ratio = n.number("plasticity_ratio", {0.0, 1.0, false, true}, e.plasticity_ratio);
  e.overlap_exponent = n.number("overlap_exponent", {1.0, 10.0, false, false}, e.overlap_exponent);
  e.adhesion_exponent =
      n.number("adhesion_exponent", {1.0, 20.0, false, false}, e.adhesion_exponent);
  e.pull_off_force =
      n.number("pull_off_force", {-std::numeric_limits<double>::infinity(), 0.0, false, false},
               e.pull_off_force);
  e.surface_energy = n.number("surface_energy", Range::non_negative(), e.surface_energy);
  e.adhesion_stiffness = n.number("adhesion_stiffness", Range::non_negative(), -1.0);
  e.tangential_stiffness_ratio = n.number("tangential_stiffness_ratio", {0.0, 10.0, true, false},
                                          e.tangential_stiffness_ratio);
  e.loading_stiffness = n.number("loading_stiffness", Range::positive(), -1.0);
  if (e.overlap_exponent != 1.5 && e.loading_stiffness < 0.0)
    n.fail("\"loading_stiffness\" k1 [N/m^n] is required when \"overlap_exponent\" is not 1.5 "
           "(k1 = (4/3) E* sqrt(R*) holds for n = 3/2 only)");
  if (n.has("adhesion_stiffness") && n.has("surface_energy"))
    n.fail("give \"adhesion_stiffness\" or \"surface_energy\", not both");
}

void read_interactions(const JsonNode& root, SimulationSetup& st, const Names& names) {
  if (!root.has("interactions")) return;
  std::vector<std::string> laws = contact_law_names();
  for (const JsonNode& n : root.array("interactions")) {
    n.allow_keys({"materials", "model", "restitution", "friction", "rolling_friction",
                  "plasticity_ratio", "overlap_exponent", "adhesion_exponent", "pull_off_force",
                  "surface_energy", "adhesion_stiffness", "tangential_stiffness_ratio",
                  "loading_stiffness"});
    const JsonNode mats = n.child("materials");
    if (!mats.raw().is_array() || mats.size() != 2)
      mats.fail("expected [\"material_a\", \"material_b\"]");
    Interaction in;
    for (int k = 0; k < 2; ++k) {
      const JsonNode e = mats.at(static_cast<std::size_t>(k));
      if (!e.raw().is_string()) e.fail("expected a material name");
      const std::string name = e.raw().get<std::string>();
      if (name != "*" && !names.index.count(name)) e.fail("unknown material \"" + name + "\"");
      (k == 0 ? in.material_a : in.material_b) = name;
    }
    for (const Interaction& other : st.interactions)
      if ((other.material_a == in.material_a && other.material_b == in.material_b) ||
          (other.material_a == in.material_b && other.material_b == in.material_a))
        mats.fail("interaction defined twice");
    in.model = n.string("model", HertzMindlin::name);
    if (!is_contact_law(in.model)) {
      std::string list;
      for (const auto& l : laws)
        list += (list.empty() ? "" : ", ") + l;
      n.child("model").fail("unknown contact model \"" + in.model + "\" (allowed: " + list + ")");
    }
    in.restitution = n.number("restitution", Range::closed(0.0, 1.0));
    in.friction = n.number("friction", Range::non_negative(), 0.0);
    in.rolling_friction = n.number("rolling_friction", Range::non_negative(), 0.0);
    read_eepa(n, in);
    st.interactions.push_back(in);
  }
}

double density_of(const SimulationSetup& st, std::int32_t m) {
  return st.materials[static_cast<std::size_t>(m)].density;
}

bool id_taken(const SimulationSetup& st, std::int64_t id) {
  for (std::int64_t other : st.particles.id)
    if (other == id) return true;
  for (const PairParticle& q : st.pairs)
    if (q.id == id) return true;
  return false;
}

/// "shape": "sphere" (default) or "pair" (rigid two-sphere particle with "aspect_ratio", default
/// 1.25 as in the seed, and body "axis").
bool read_shape(const JsonNode& n, double& aspect_ratio) {
  const bool pair = n.choice("shape", {"sphere", "pair"}, "sphere") == "pair";
  if (!pair && n.has("aspect_ratio"))
    n.child("aspect_ratio").fail("\"aspect_ratio\" needs \"shape\": \"pair\"");
  aspect_ratio = n.number("aspect_ratio", Range::closed(1.0, 2.0), 1.25);
  return pair;
}

void read_particles(const JsonNode& root, SimulationSetup& st, const Names& names) {
  if (!root.has("particles")) return;
  for (const JsonNode& p : root.array("particles")) {
    p.allow_keys({"id", "position", "velocity", "spin", "radius", "material", "shape",
                  "aspect_ratio", "axis"});
    const std::int64_t id = p.integer(
        "id", 0, (1LL << 62), static_cast<long long>(st.particles.size() + st.pairs.size()));
    if (id_taken(st, id)) p.child("id").fail("duplicate particle id " + std::to_string(id));
    const std::int32_t mat = names.get(p, "material");
    if (st.materials[static_cast<std::size_t>(mat)].rigid)
      p.child("material").fail("particles cannot be made of a rigid material");
    const Vec3 x = v3(p.vec3("position"));
    if (!st.domain.contains(x)) p.child("position").fail("outside the domain");
    double ar = 1.0;
    const bool pair = read_shape(p, ar);
    const Vec3 v = v3(p.vec3("velocity", {0, 0, 0})), w = v3(p.vec3("spin", {0, 0, 0}));
    const double r = p.number("radius", Range::positive());
    if (pair) {
      st.pairs.push_back({id, x, v, w, unit(p, "axis", {0, 0, 1}), r, ar, mat});
    } else {
      if (p.has("axis")) p.child("axis").fail("\"axis\" needs \"shape\": \"pair\"");
      st.particles.add(id, x, v, w, r, density_of(st, mat), mat);
    }
  }
}

/// Random sequential placement without overlap, seeded (a lattice would order the packing).
void generate(const JsonNode& root, SimulationSetup& st, const Names& names, std::uint64_t seed) {
  if (!root.has("generate")) return;
  Random rng(seed);
  std::int64_t next_id = 0;
  for (std::int64_t id : st.particles.id)
    next_id = std::max(next_id, id + 1);
  for (const PairParticle& q : st.pairs)
    next_id = std::max(next_id, q.id + 1);
  for (const JsonNode& g : root.array("generate")) {
    g.allow_keys({"count", "mass", "material", "radius", "radius_min", "radius_max", "region",
                  "velocity", "shape", "aspect_ratio"});
    double ar = 1.0;
    const bool pair = read_shape(g, ar);
    // A number of particles, or a total mass [kg] filled particle by particle.
    if (g.has("count") == g.has("mass")) g.fail("give exactly one of \"count\" or \"mass\" [kg]");
    const long long count = g.has("count") ? g.integer("count", 1, 10'000'000) : 10'000'000;
    const double target_mass = g.number("mass", Range::positive(), 0.0);
    double placed_mass = 0.0;
    const std::int32_t mat = names.get(g, "material");
    if (st.materials[static_cast<std::size_t>(mat)].rigid)
      g.child("material").fail("particles cannot be made of a rigid material");
    double rlo, rhi;
    if (g.has("radius")) {
      if (g.has("radius_min") || g.has("radius_max"))
        g.fail("give \"radius\" or \"radius_min\"/\"radius_max\"");
      rlo = rhi = g.number("radius", Range::positive());
    } else {
      rlo = g.number("radius_min", Range::positive());
      rhi = g.number("radius_max", {rlo, 1e300, false, false});
    }
    const Vec3 vel = v3(g.vec3("velocity", {0, 0, 0}));
    // Pairs are placed by their bounding sphere, radius r AR about the centre of mass.
    const double bound = pair ? ar : 1.0;
    rlo *= bound;
    rhi *= bound;
    const JsonNode reg = g.child("region");
    reg.allow_keys({"type", "min", "max", "center", "radius", "z_min", "z_max"});
    const std::string type = reg.choice("type", {"box", "cylinder"}, "box");
    Vec3 lo, hi, c;
    double rc = 0.0;
    if (type == "box") {
      lo = v3(reg.vec3("min"));
      hi = v3(reg.vec3("max"));
      if (!(hi.x - lo.x > 2 * rhi && hi.y - lo.y > 2 * rhi && hi.z - lo.z > 2 * rhi))
        reg.fail(
            "box must be larger than a particle diameter in every direction (max > min + 2 r)");
    } else {
      c = v3(reg.vec3("center"));
      rc = reg.number("radius", {rhi, 1e300, true, false});
      lo = {c.x - rc, c.y - rc, reg.number("z_min", Range::any())};
      hi = {c.x + rc, c.y + rc, reg.number("z_max", {lo.z + 2 * rhi, 1e300, true, false})};
    }
    if (!st.domain.contains(lo) || !st.domain.contains(hi))
      reg.fail("region must lie inside the domain");

    // Uniform hash grid of cell 2 rhi over the region for the overlap test.
    const double cell = 2.0 * rhi;
    auto key = [&](const Vec3& x) {
      const auto ix = static_cast<std::int64_t>(std::floor((x.x - lo.x) / cell));
      const auto iy = static_cast<std::int64_t>(std::floor((x.y - lo.y) / cell));
      const auto iz = static_cast<std::int64_t>(std::floor((x.z - lo.z) / cell));
      return (ix * 1000003 + iy) * 1000033 + iz;
    };
    std::unordered_map<std::int64_t, std::vector<std::size_t>> bins;
    std::vector<Vec3> px;
    std::vector<double> pr;
    for (std::size_t i = 0; i < st.particles.size(); ++i) {
      px.push_back(st.particles.x[i]);
      pr.push_back(st.particles.r[i]);
    }
    for (const PairParticle& q : st.pairs) {
      px.push_back(q.x);
      pr.push_back(q.radius * q.aspect_ratio);
    }
    for (std::size_t i = 0; i < px.size(); ++i)
      bins[key(px[i])].push_back(i);
    // Give up once 20000 consecutive attempts fail: the region is as full as random sequential
    // addition can make it (about 38 % solid fraction for monodisperse spheres).
    long long placed = 0, failures = 0;
    while (placed < count && failures < 20000 &&
           !(target_mass > 0.0 && placed_mass >= target_mass)) {
      ++failures;
      const double r = rlo == rhi ? rlo : rng.uniform(rlo, rhi);
      Vec3 x;
      if (type == "box") {
        x = {rng.uniform(lo.x + r, hi.x - r), rng.uniform(lo.y + r, hi.y - r),
             rng.uniform(lo.z + r, hi.z - r)};
      } else {
        // Uniform in the disc: radius sqrt(u) (R - r).
        const double rr = std::sqrt(rng.uniform()) * (rc - r);
        const double phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
        x = {c.x + rr * std::cos(phi), c.y + rr * std::sin(phi), rng.uniform(lo.z + r, hi.z - r)};
      }
      bool free = true;
      for (int dx = -1; dx <= 1 && free; ++dx)
        for (int dy = -1; dy <= 1 && free; ++dy)
          for (int dz = -1; dz <= 1 && free; ++dz) {
            auto it = bins.find(key(x + Vec3{dx * cell, dy * cell, dz * cell}));
            if (it == bins.end()) continue;
            for (std::size_t j : it->second)
              if (norm2(px[j] - x) < (r + pr[j]) * (r + pr[j])) {
                free = false;
                break;
              }
          }
      if (!free) continue;
      const double rs = r / bound, rho = density_of(st, mat);
      placed_mass += pair ? pair_mass_properties(rs, 2.0 * rs * (ar - 1.0), rho).mass
                          : rho * 4.0 / 3.0 * std::numbers::pi * rs * rs * rs;
      if (pair) {
        // Uniform random orientation: cos(theta) uniform in [-1, 1], azimuth uniform.
        const double cz = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
        const double sz = std::sqrt(std::max(0.0, 1.0 - cz * cz));
        st.pairs.push_back({next_id++,
                            x,
                            vel,
                            {},
                            {sz * std::cos(phi), sz * std::sin(phi), cz},
                            r / bound,
                            ar,
                            mat});
      } else {
        st.particles.add(next_id++, x, vel, {}, r, density_of(st, mat), mat);
      }
      px.push_back(x);
      pr.push_back(r);
      bins[key(x)].push_back(px.size() - 1);
      ++placed;
      failures = 0;
    }
    if (target_mass > 0.0 && placed_mass < target_mass)
      g.child("mass").fail("could place only " + fmt_g(placed_mass, 6) + " of " +
                           fmt_g(target_mass, 6) +
                           " kg without overlap; enlarge the region or reduce the mass");
    if (target_mass <= 0.0 && placed < count)
      g.child("count").fail("could place only " + std::to_string(placed) + " of " +
                            std::to_string(count) +
                            " particles without overlap; enlarge the region or reduce the count");
  }
}

Motion read_motion(const JsonNode& w, const Vec3& default_origin) {
  Motion motion;
  motion.origin = default_origin;
  if (!w.has("motion")) return motion;
  const JsonNode m = w.child("motion");
  m.allow_keys({"velocity", "angular_velocity", "axis", "origin", "start", "end"});
  motion.velocity = v3(m.vec3("velocity", {0, 0, 0}));
  motion.angular_velocity = m.number("angular_velocity", Range::any(), 0.0);
  motion.axis = unit(m, "axis", {0, 0, 1});
  motion.origin = v3(m.vec3("origin", {default_origin.x, default_origin.y, default_origin.z}));
  motion.start = m.number("start", Range::non_negative(), 0.0);
  motion.end = m.number("end", {motion.start, 1e300, true, false}, 1e300);
  return motion;
}

/// Geometry of a mesh wall: an STL file (path relative to the scenario file) or a procedural shape.
TriangleMesh read_mesh_geometry(const JsonNode& w) {
  if (w.has("stl") == w.has("shape"))
    w.fail("a mesh wall needs exactly one of \"stl\" or \"shape\"");
  if (w.has("stl")) {
    std::string path = w.string("stl");
    if (!path.empty() && path[0] != '/') {
      const auto slash = w.file().find_last_of('/');
      if (slash != std::string::npos) path = w.file().substr(0, slash + 1) + path;
    }
    StlOptions opt;
    opt.scale = w.number("scale", Range::positive(), 1.0);
    opt.flip = w.boolean("flip", false);
    opt.side = w.choice("side", {"outside", "inside"}, "outside") == "inside" ? MeshSide::inside
                                                                              : MeshSide::outside;
    try {
      return read_stl(path, opt);
    } catch (const InputError& e) {
      w.child("stl").fail(e.what());
    }
  }
  for (const char* k : {"scale", "flip", "side"})
    if (w.has(k)) w.child(k).fail(std::string("\"") + k + "\" applies to \"stl\" meshes only");
  const JsonNode sh = w.child("shape");
  const std::string type = sh.choice("type", {"rectangle", "disc", "cylinder", "box"}, "rectangle");
  auto count = [&](const char* key, long long fallback) {
    return static_cast<int>(sh.integer(key, 1, 100000, fallback));
  };
  if (type == "rectangle") {
    sh.allow_keys({"type", "center", "normal", "u_direction", "size_u", "size_v", "nu", "nv"});
    return make_rectangle(v3(sh.vec3("center")), unit(sh, "normal", {0, 0, 1}),
                          unit(sh, "u_direction", {1, 0, 0}),
                          sh.number("size_u", Range::positive()),
                          sh.number("size_v", Range::positive()), count("nu", 1), count("nv", 1));
  }
  if (type == "disc") {
    sh.allow_keys({"type", "center", "normal", "radius", "segments", "rings"});
    return make_disc(v3(sh.vec3("center")), unit(sh, "normal", {0, 0, 1}),
                     sh.number("radius", Range::positive()), count("segments", 64),
                     count("rings", 4));
  }
  if (type == "cylinder") {
    sh.allow_keys(
        {"type", "center", "axis", "radius", "z_min", "z_max", "segments", "layers", "inward"});
    const double z0 = sh.number("z_min", Range::any());
    return make_cylinder_shell(v3(sh.vec3("center")), unit(sh, "axis", {0, 0, 1}),
                               sh.number("radius", Range::positive()), z0,
                               sh.number("z_max", {z0, 1e300, true, false}), count("segments", 96),
                               count("layers", 8), sh.boolean("inward", true));
  }
  sh.allow_keys({"type", "min", "max", "inward", "divisions"});
  return make_box(v3(sh.vec3("min")), v3(sh.vec3("max")), sh.boolean("inward", true),
                  count("divisions", 1));
}

void read_walls(const JsonNode& root, SimulationSetup& st, const Names& names) {
  if (!root.has("walls")) return;
  std::vector<std::string> seen;
  for (const JsonNode& w : root.array("walls")) {
    const std::string type = w.choice("type", {"plane", "disc", "cylinder", "mesh"}, "plane");
    if (type == "mesh")
      w.allow_keys({"name", "type", "material", "stl", "scale", "flip", "side", "shape",
                    "cell_size", "merge_angle", "motion", "torque_point", "torque_axis"});
    else
      w.allow_keys({"name", "type", "material", "point", "normal", "axis", "radius", "axial_min",
                    "axial_max", "motion", "torque_point", "torque_axis"});
    const std::string name = w.string("name");
    if (!safe_name(name))
      w.child("name").fail("use letters, digits, '_' and '-' only (it names a file)");
    for (const std::string& other : seen)
      if (other == name) w.child("name").fail("duplicate wall name \"" + name + "\"");
    seen.push_back(name);
    const int material = names.get(w, "material");

    if (type == "mesh") {
      MeshWall mw;
      mw.name = name;
      mw.material = material;
      MeshContactOptions opt;
      opt.merge_angle = w.number("merge_angle", Range::closed(0.0, 1.5), opt.merge_angle);
      mw.grid = std::make_shared<const MeshGrid>(
          read_mesh_geometry(w), w.number("cell_size", Range::positive(), 0.0), opt);
      mw.motion = read_motion(w, {0, 0, 0});
      mw.torque_point =
          v3(w.vec3("torque_point", {mw.motion.origin.x, mw.motion.origin.y, mw.motion.origin.z}));
      mw.torque_axis = unit(w, "torque_axis", mw.motion.axis);
      st.meshes.push_back(std::move(mw));
      continue;
    }

    Wall wall;
    wall.name = name;
    wall.material = material;
    WallGeometry& g = wall.geometry;
    g.point = v3(w.vec3("point"));
    if (type == "plane") {
      g.type = WallType::plane;
      g.normal = unit(w, "normal", {0, 0, 1});
    } else if (type == "disc") {
      g.type = WallType::disc;
      g.normal = unit(w, "normal", {0, 0, 1});
      g.radius = w.number("radius", Range::positive());
    } else {
      g.type = WallType::cylinder;
      g.normal = unit(w, "axis", {0, 0, 1});
      g.radius = w.number("radius", Range::positive());
      g.axial_min = w.number("axial_min", Range::any(), -1e300);
      g.axial_max = w.number("axial_max", {g.axial_min, 1e300, true, false}, 1e300);
    }
    if (type != "cylinder" && w.has("axis"))
      w.child("axis").fail("\"axis\" is for cylinders; use \"normal\"");
    if (type == "plane" && w.has("radius")) w.child("radius").fail("a plane has no radius");
    wall.motion = read_motion(w, g.point);
    wall.torque_point = v3(
        w.vec3("torque_point", {wall.motion.origin.x, wall.motion.origin.y, wall.motion.origin.z}));
    wall.torque_axis = unit(w, "torque_axis", wall.motion.axis);
    st.walls.push_back(wall);
  }
}

void read_time_step(const JsonNode& root, SimulationSetup& st) {
  const JsonNode t = root.child("time_step");
  if (t.raw().is_number()) {
    st.time_step.dt = t.as_number(Range::positive());
    return;
  }
  t.allow_keys({"dt", "max_rayleigh_fraction", "max_contact_fraction", "reference_speed", "force"});
  st.time_step.dt = t.number("dt", Range::positive());
  st.time_step.max_rayleigh_fraction =
      t.number("max_rayleigh_fraction", {0.0, 1.0, true, false}, 0.3);
  st.time_step.max_contact_fraction =
      t.number("max_contact_fraction", {0.0, 1.0, true, false}, 0.1);
  st.time_step.reference_speed = t.number("reference_speed", Range::positive(), 0.0);
  st.time_step.force = t.boolean("force", false);
}

void read_output(const JsonNode& root, Scenario& sc) {
  if (!root.has("output")) return;
  const JsonNode o = root.child("output");
  o.allow_keys({"history_steps", "history_interval", "history_particles", "energy_steps",
                "geometry", "checkpoint_steps", "vtk_steps", "vtk_interval", "vtk_encoding",
                "vtk_bodies"});
  OutputOptions& out = sc.output;
  if (o.has("history_steps") && o.has("history_interval"))
    o.fail("give \"history_steps\" or \"history_interval\", not both");
  out.history_steps = o.integer("history_steps", 1, 1LL << 40, 0);
  out.history_interval = o.number("history_interval", Range::positive(), 0.0);
  out.energy_steps = o.integer("energy_steps", 1, 1LL << 40, 0);
  out.geometry = o.boolean("geometry", true);
  out.checkpoint_steps = o.integer("checkpoint_steps", 1, 1LL << 40, 0);
  if (o.has("vtk_steps") && o.has("vtk_interval"))
    o.fail("give \"vtk_steps\" or \"vtk_interval\", not both");
  out.vtk_steps = o.integer("vtk_steps", 1, 1LL << 40, 0);
  out.vtk_interval = o.number("vtk_interval", Range::positive(), 0.0);
  out.vtk_encoding = o.choice("vtk_encoding", {"ascii", "raw"}, "ascii") == "raw"
                         ? VtkEncoding::raw
                         : VtkEncoding::ascii;
  out.vtk_bodies = o.boolean("vtk_bodies", true);
  if (o.has("history_particles")) {
    const JsonNode h = o.child("history_particles");
    if (h.raw().is_string()) {
      const std::string s = o.choice("history_particles", {"all", "none"}, "all");
      out.history = s == "all" ? OutputOptions::Select::all : OutputOptions::Select::none;
    } else if (h.raw().is_array()) {
      out.history = OutputOptions::Select::list;
      for (std::size_t i = 0; i < h.size(); ++i) {
        const JsonNode e = h.at(i);
        if (!e.raw().is_number_integer()) e.fail("expected a particle id (integer)");
        out.history_ids.push_back(e.raw().get<std::int64_t>());
      }
    } else {
      h.fail("expected \"all\", \"none\" or an array of particle ids");
    }
  }
}

} // namespace

Scenario parse_scenario(const nlohmann::json& j, const std::string& file) {
  const JsonNode root(j, file);
  root.allow_keys({"name", "description", "seed", "threads", "domain", "gravity", "materials",
                   "interactions", "particles", "generate", "walls", "time_step", "settle",
                   "duration", "neighbor", "failure", "output", "energy_budget"});
  Scenario sc;
  SimulationSetup& st = sc.setup;
  sc.name = root.string("name", "scenario");
  if (root.has("description")) (void)root.string("description");
  sc.seed = static_cast<std::uint64_t>(root.integer("seed", 0, (1LL << 62), 1));
  st.threads = static_cast<int>(root.integer("threads", 0, 1024, 0));
  st.energy_budget = root.boolean("energy_budget", false);
  {
    const JsonNode d = root.child("domain");
    d.allow_keys({"min", "max"});
    st.domain.lo = v3(d.vec3("min"));
    st.domain.hi = v3(d.vec3("max"));
    if (!(st.domain.hi.x > st.domain.lo.x && st.domain.hi.y > st.domain.lo.y &&
          st.domain.hi.z > st.domain.lo.z))
      d.child("max").fail("must exceed \"min\" in every coordinate");
  }
  st.gravity = v3(root.vec3("gravity", {0.0, 0.0, -9.81}));
  Names names;
  read_materials(root, st, names);
  read_interactions(root, st, names);
  read_particles(root, st, names);
  generate(root, st, names, sc.seed);
  read_walls(root, st, names);
  read_time_step(root, st);
  if (root.has("settle")) {
    const JsonNode se = root.child("settle");
    se.allow_keys({"kinetic_energy", "max_time", "check_steps"});
    sc.settle = true;
    sc.settle_options.kinetic_energy = se.number("kinetic_energy", Range::positive(), 1e-5);
    sc.settle_options.max_time = se.number("max_time", Range::positive(), 5.0);
    sc.settle_options.check_steps = se.integer("check_steps", 1, 1LL << 40, 100);
  }
  sc.duration = root.number("duration", Range::non_negative());
  if (root.has("neighbor")) {
    const JsonNode n = root.child("neighbor");
    n.allow_keys({"skin", "reorder", "mesh_near_lists"});
    st.neighbor.skin = n.number("skin", Range::positive(), 0.0);
    st.neighbor.reorder = n.boolean("reorder", true);
    st.neighbor.mesh_near_lists = n.boolean("mesh_near_lists", true);
  }
  if (root.has("failure")) {
    const JsonNode f = root.child("failure");
    f.allow_keys({"blowup_factor", "check_interval"});
    st.failure.blowup_factor = f.number("blowup_factor", {1.0, 1e300, false, false}, 100.0);
    st.failure.check_interval = f.integer("check_interval", 1, 1LL << 40, 100);
  }
  read_output(root, sc);
  if (sc.output.history == OutputOptions::Select::list)
    for (std::size_t i = 0; i < sc.output.history_ids.size(); ++i) {
      if (!id_taken(st, sc.output.history_ids[i]))
        root.child("output").child("history_particles").at(i).fail("no particle has this id");
    }

  // Everything the engine itself checks (interactions present for every pair in use, the time
  // step against the Rayleigh and contact limits) is checked here too, before anything runs.
  try {
    const TimeStepReport r = Simulation::check_time_step(st);
    if (!r.ok && !st.time_step.force) root.child("time_step").fail(r.problem);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    if (msg.rfind(file + ":", 0) == 0) throw;
    const bool inter = msg.find("interaction") != std::string::npos;
    throw InputError(file + ": " + (inter ? "/interactions" : "/") + ": " + msg);
  }
  return sc;
}

Scenario load_scenario(const std::string& file) {
  return parse_scenario(JsonNode::load_file(file), file);
}

} // namespace demcal::engine
