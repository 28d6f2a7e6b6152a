// Scene loading: JSON -> validated Scene, with fills expanded (docs/scenes.md).
// The JSON rule reader is host/scene_json.h; the fills, and their
// expansion, host/scene_fills.h.
//
// Everything is read into a local Scene and returned only at the end, so an
// error never leaves a half-built scene behind.

#include "host/scene.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "host/bounded_file.h"
#include "host/errors.h"
#include "host/scene_fills.h"
#include "host/scene_json.h"

namespace hetsim {
namespace {

using namespace scene_detail;

class SceneReader {
 public:
  explicit SceneReader(const std::string& source) : in_(source) { scene_.source = source; }

  // One use per reader: the scene is moved out at the end.
  Scene read(const json& root) {
    in_.object(root, "", {"domain", "gravity", "dt", "material", "walls", "bodies", "small", "large"});
    read_domain(in_.require(root, "", "domain"));
    scene_.gravity = in_.optional_point(root, "", "gravity");
    // The contact model divides by dt in float.
    constexpr Rule kTimeStep{[](double x) { return x > 0 && std::isfinite(1.0f / float(x)); },
                             "must be >= 2.94e-39 s (1 / dt must fit in a 32-bit float)"};
    if (const json* dt = Reader::find(root, "dt")) scene_.dt = in_.number(*dt, "dt", kTimeStep);
    read_material(in_.require(root, "", "material"));
    if (const json* walls = Reader::find(root, "walls")) read_walls(*walls);
    if (const json* bodies = Reader::find(root, "bodies")) read_bodies(*bodies);

    // Both sections are validated before anything is expanded; large particles
    // are placed before small fills, which step around them.
    const json* small = Reader::find(root, "small");
    const json* large = Reader::find(root, "large");
    std::vector<SmallFill> small_fills;
    std::vector<LargeFill> large_fills;
    if (small) small_fills = read_small(*small);
    if (large) large_fills = read_large(*large);
    expand_fills(scene_, large_fills, small_fills, in_);
    if (scene_.fluid && scene_.fluid->solver == FluidSolver::sph && !scene_.large.empty())
      in_.fail("small.fluid.solver", fluid_solver_,
               "the sph solver does not couple with large particles yet (" + std::to_string(scene_.large.size()) +
                   " in this scene); use \"pbf\" for coupling");

    if (scene_.small.empty() && scene_.large.empty())
      in_.fail("", nullptr, "the scene has no particles (give small or large particles or fills)");
    return std::move(scene_);
  }

 private:
  // --- top-level sections --------------------------------------------------

  void read_domain(const json& v) {
    in_.object(v, "domain", {"min", "max"});
    scene_.domain_min = in_.numbers<2>(in_.require(v, "domain", "min"), "domain.min", "[x, y]");
    scene_.domain_max = in_.numbers<2>(in_.require(v, "domain", "max"), "domain.max", "[x, y]");
    if (!(scene_.domain_min[0] < scene_.domain_max[0] && scene_.domain_min[1] < scene_.domain_max[1]))
      in_.fail("domain.max", &v["max"], "must be greater than domain.min " + fmt_point(scene_.domain_min) + " on both axes");
  }

  void read_material(const json& v) {
    in_.object(v, "material", {"stiffness", "restitution", "friction", "tangential", "tangential_stiffness_ratio",
                               "tangential_damping_ratio", "rolling_friction"});
    Material& m = scene_.material;
    m.stiffness = in_.required_number(v, "material", "stiffness", kPositive);
    m.restitution = in_.required_number(v, "material", "restitution", kUnitClosed);
    m.friction = in_.optional_number(v, "material", "friction", 0.0f, kNonNegative);
    if (const json* law = Reader::find(v, "tangential")) {
      const std::string name = law->is_string() ? law->get<std::string>() : "";
      if (name == "viscous") m.tangential = TangentialLaw::viscous;
      else if (name != "spring") in_.fail("material.tangential", law, "must be \"spring\" or \"viscous\"");
    }
    // Fields of the spring law only: refused with the viscous one rather than ignored.
    for (const char* key : {"tangential_stiffness_ratio", "tangential_damping_ratio", "rolling_friction"})
      if (m.tangential == TangentialLaw::viscous && Reader::find(v, key))
        in_.fail(join("material", key), Reader::find(v, key),
                 "belongs to the spring law; it has no effect with \"tangential\": \"viscous\"");
    m.tangential_stiffness_ratio = in_.optional_number(v, "material", "tangential_stiffness_ratio", 2.0f / 7.0f, kPositive);
    m.tangential_damping_ratio = in_.optional_number(v, "material", "tangential_damping_ratio", 0.5f, kNonNegative);
    m.rolling_friction = in_.optional_number(v, "material", "rolling_friction", 0.0f, kNonNegative);
  }

  void read_walls(const json& v) {
    in_.array(v, "walls", "wall groups");
    for (std::size_t g = 0; g < v.size(); ++g) {
      const std::string path = at("walls", g);
      const json& group = in_.object(v[g], path, {"segments", "motion"});
      const std::string seg_path = join(path, "segments");
      const json& segs = in_.array(in_.require(group, path, "segments"), seg_path, "segments [ax, ay, bx, by]");
      if (segs.empty()) in_.fail(seg_path, &segs, "must hold at least one segment [ax, ay, bx, by]");
      WallGroup out;
      for (std::size_t s = 0; s < segs.size(); ++s) {
        auto [ax, ay, bx, by] = in_.numbers<4>(segs[s], at(seg_path, s), "[ax, ay, bx, by]");
        if (ax == bx && ay == by) in_.fail(at(seg_path, s), &segs[s], "has zero length (its two end points are equal)");
        out.segments.push_back({{ax, ay}, {bx, by}});
      }
      if (const json* m = Reader::find(group, "motion")) out.motion = read_motion(*m, join(path, "motion"));
      scene_.walls.push_back(std::move(out));
    }
  }

  WallMotion read_motion(const json& v, const std::string& path) const {
    in_.object(v, path, {"pivot", "velocity", "angular_velocity_deg", "translation_amplitude", "rotation_amplitude_deg",
                         "period", "phase_deg"});
    auto radians = [](float deg) { return static_cast<float>(deg * (std::numbers::pi / 180.0)); };
    WallMotion m;
    m.pivot = in_.optional_point(v, path, "pivot");
    m.velocity = in_.optional_point(v, path, "velocity");
    m.angular_velocity = radians(in_.optional_number(v, path, "angular_velocity_deg", 0.0f, kAnyNumber));
    m.translation_amplitude = in_.optional_point(v, path, "translation_amplitude");
    m.rotation_amplitude = radians(in_.optional_number(v, path, "rotation_amplitude_deg", 0.0f, kAnyNumber));
    m.period = in_.optional_number(v, path, "period", 0.0f, kNonNegative);
    m.phase = radians(in_.optional_number(v, path, "phase_deg", 0.0f, kAnyNumber));
    bool oscillates = m.translation_amplitude[0] != 0 || m.translation_amplitude[1] != 0 || m.rotation_amplitude != 0;
    if (oscillates && m.period <= 0)
      in_.fail(join(path, "period"), Reader::find(v, "period"),
               "must be > 0 when translation_amplitude or rotation_amplitude_deg is nonzero");
    return m;
  }

  // Box2D welds polygon vertices closer than half its linear slop (5 mm), so
  // shorter edges would silently change the shape.
  static constexpr float kMinBodyEdge = 0.005f;

  void read_bodies(const json& v) {
    in_.array(v, "bodies", "rigid bodies");
    for (std::size_t b = 0; b < v.size(); ++b) {
      const std::string path = at("bodies", b);
      const json& body = in_.object(v[b], path,
                                    {"shape", "size", "vertices", "radius", "position", "angle_deg", "velocity",
                                     "angular_velocity_deg", "density", "friction", "restitution"});
      RigidBody out;
      const json& shape = in_.require(body, path, "shape");
      const std::string shape_path = join(path, "shape");
      const std::string name = shape.is_string() ? shape.get<std::string>() : "";
      auto allow_only = [&](const char* key) {
        for (const char* other : {"size", "vertices", "radius"})
          if (std::strcmp(other, key) != 0 && Reader::find(body, other))
            in_.fail(join(path, other), Reader::find(body, other), "does not apply to shape '" + name + "' (give " + key + ")");
      };
      if (name == "box") {
        allow_only("size");
        const std::string size_path = join(path, "size");
        auto [w, h] = in_.numbers<2>(in_.require(body, path, "size"), size_path, "[width, height]");
        if (!(w >= kMinBodyEdge && h >= kMinBodyEdge))
          in_.fail(size_path, &body["size"], "both sides must be >= " + fmt(kMinBodyEdge) + " m (Box2D's smallest edge)");
        out.shape = BodyShape::box;
        out.vertices = {{-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}};
      } else if (name == "polygon") {
        allow_only("vertices");
        out.shape = BodyShape::polygon;
        out.vertices = read_polygon(in_.require(body, path, "vertices"), join(path, "vertices"));
      } else if (name == "circle") {
        allow_only("radius");
        out.shape = BodyShape::circle;
        out.radius = in_.required_number(body, path, "radius", kPositive);
        if (out.radius < kMinBodyEdge)
          in_.fail(join(path, "radius"), &body["radius"], "must be >= " + fmt(kMinBodyEdge) + " m (Box2D's smallest size)");
      } else {
        in_.fail(shape_path, &shape, "must be \"box\", \"polygon\" or \"circle\"");
      }
      auto radians = [](float deg) { return static_cast<float>(deg * (std::numbers::pi / 180.0)); };
      const std::string position_path = join(path, "position");
      out.position = in_.numbers<2>(in_.require(body, path, "position"), position_path, "[x, y]");
      check_in_domain(out.position[0], out.position[1], position_path, body["position"]);
      out.angle = radians(in_.optional_number(body, path, "angle_deg", 0.0f, kAnyNumber));
      out.velocity = in_.optional_point(body, path, "velocity");
      out.angular_velocity = radians(in_.optional_number(body, path, "angular_velocity_deg", 0.0f, kAnyNumber));
      out.density = in_.required_number(body, path, "density", kPositive);
      out.friction = in_.optional_number(body, path, "friction", scene_.material.friction, kNonNegative);
      out.restitution = in_.optional_number(body, path, "restitution", scene_.material.restitution, kUnitClosed);
      scene_.bodies.push_back(std::move(out));
    }
  }

  // 3 to 8 points (Box2D's limit) of a strictly convex polygon, in either
  // winding; returned counter-clockwise.
  std::vector<std::array<float, 2>> read_polygon(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() < 3 || v.size() > 8)
      in_.fail(path, &v, "must be an array of 3 to 8 points [x, y] (Box2D's polygon limit)");
    std::vector<std::array<float, 2>> points;
    for (std::size_t i = 0; i < v.size(); ++i) points.push_back(in_.numbers<2>(v[i], at(path, i), "[x, y]"));
    const std::size_t n = points.size();
    auto edge = [&](std::size_t i) {
      const auto& a = points[i];
      const auto& b = points[(i + 1) % n];
      return std::array<double, 2>{double(b[0]) - a[0], double(b[1]) - a[1]};
    };
    double area2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& a = points[i];
      const auto& b = points[(i + 1) % n];
      area2 += double(a[0]) * b[1] - double(b[0]) * a[1];
      const auto e = edge(i);
      if (std::hypot(e[0], e[1]) < kMinBodyEdge)
        in_.fail(at(path, (i + 1) % n), &v[(i + 1) % n],
                 "is closer than " + fmt(kMinBodyEdge) + " m to the point before it (Box2D would merge them)");
    }
    const double sign = area2 > 0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto e0 = edge(i), e1 = edge((i + 1) % n);
      if (sign * (e0[0] * e1[1] - e0[1] * e1[0]) <= 0)
        in_.fail(at(path, (i + 1) % n), &v[(i + 1) % n], "makes the polygon non-convex or degenerate (Box2D needs a strictly convex polygon)");
    }
    if (sign < 0) std::reverse(points.begin(), points.end());
    return points;
  }


  std::vector<SmallFill> read_small(const json& v) {
    in_.object(v, "small", {"radius", "density", "fluid", "neighbour_skin", "particles", "fills"});
    scene_.small_radius = in_.required_number(v, "small", "radius", kPositive);
    scene_.small_density = in_.required_number(v, "small", "density", kPositive);
    if (const json* fluid = Reader::find(v, "fluid")) read_fluid(*fluid);
    if (const json* skin = Reader::find(v, "neighbour_skin")) {
      if (scene_.fluid)
        in_.fail("small.neighbour_skin", skin,
                 "belongs to grains; a fluid searches its neighbours every step (leave the field out)");
      scene_.neighbour_skin =
          in_.required_number(v, "small", "neighbour_skin", Rule{neighbour_skin_in_range, kNeighbourSkinRule});
    }
    if (const json* list = Reader::find(v, "particles")) {
      in_.array(*list, "small.particles", "particles [x, y, vx, vy]");
      check_room(in_, 0, list->size(), kMaxSmall, "small", "small.particles", list);
      for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string path = at("small.particles", i);
        auto [x, y, vx, vy] = in_.numbers<4>((*list)[i], path, "[x, y, vx, vy]");
        check_in_domain(x, y, path, (*list)[i]);
        scene_.small.push_back({x, y, vx, vy});
      }
    }
    std::vector<SmallFill> fills;
    for_each_fill(v, "small", [&](const json& f, const std::string& path) { fills.push_back(read_small_fill(f, path)); });
    return fills;
  }

  // The small particles' fluid material (docs/scenes.md, "small.fluid").
  // Each solver has fields of its own; one given with the other solver is
  // an error naming it.
  void read_fluid(const json& v) {
    const std::string path = "small.fluid";
    in_.object(v, path, {"solver", "rest_density", "smoothing", "iterations", "viscosity", "relaxation",
                         "pressure_stiffness", "near_pressure_stiffness"});
    FluidMaterial f;
    fluid_solver_ = Reader::find(v, "solver");
    if (fluid_solver_) {
      const std::string name = fluid_solver_->is_string() ? fluid_solver_->get<std::string>() : "";
      if (name == "sph") f.solver = FluidSolver::sph;
      else if (name != "pbf")
        in_.fail(join(path, "solver"), fluid_solver_,
                 "must be \"pbf\" (position-based fluids) or \"sph\" (force-based SPH)");
    }
    if (!scene_.bodies.empty() && f.solver == FluidSolver::sph) {
      in_.fail(join(path, "solver"), fluid_solver_,
               "the sph solver does not couple with rigid bodies (" + std::to_string(scene_.bodies.size()) +
                   " in this scene); use \"pbf\" for coupling");
    }
    const bool sph = f.solver == FluidSolver::sph;
    auto only_for = [&](const char* key, bool allowed, const char* solver) {
      if (const json* x = Reader::find(v, key); x && !allowed)
        in_.fail(join(path, key), x, std::string("belongs to the ") + solver + " solver only (solver is \"" +
                                         fluid_solver_name(f.solver) + "\"); remove it or set \"solver\": \"" +
                                         solver + "\"");
    };
    only_for("iterations", !sph, "pbf");
    only_for("relaxation", !sph, "pbf");
    only_for("pressure_stiffness", sph, "sph");
    only_for("near_pressure_stiffness", sph, "sph");
    f.rest_density = in_.optional_number(v, path, "rest_density", scene_.small_density, kPositive);
    constexpr Rule kSmoothing{[](double x) { return x >= 1.0 && x <= 4.0; }, "must be in [1, 4] (h in particle spacings)"};
    f.smoothing = in_.optional_number(v, path, "smoothing", f.smoothing, kSmoothing);
    if (const json* it = Reader::find(v, "iterations")) {
      const std::uint64_t n = in_.integer(*it, join(path, "iterations"), 1);
      if (n > 100) in_.fail(join(path, "iterations"), it, "must be in [1, 100]");
      f.iterations = int(n);
    }
    if (sph) {
      constexpr Rule kAlpha{[](double x) { return x >= 0 && x <= 1; },
                            "must be in [0, 1] (sph: alpha of the viscosity mu = alpha c / h)"};
      f.viscosity = in_.optional_number(v, path, "viscosity", kSphDefaultViscosity, kAlpha);
      if (const json* k = Reader::find(v, "pressure_stiffness"))
        f.pressure_stiffness = in_.number(*k, join(path, "pressure_stiffness"), kPositive);
      if (const json* k = Reader::find(v, "near_pressure_stiffness"))
        f.near_pressure_stiffness = in_.number(*k, join(path, "near_pressure_stiffness"), kNonNegative);
    } else {
      constexpr Rule kXsph{[](double x) { return x >= 0 && x <= 1; }, "must be in [0, 1] (pbf: XSPH's c)"};
      f.viscosity = in_.optional_number(v, path, "viscosity", f.viscosity, kXsph);
    }
    f.relaxation = in_.optional_number(v, path, "relaxation", f.relaxation, kPositive);
    scene_.fluid = f;
  }

  SmallFill read_small_fill(const json& v, const std::string& path) const {
    in_.object(v, path, {"rect", "count", "spacing", "velocity", "jitter", "seed"});
    SmallFill f;
    f.spec = &v;
    f.path = path;
    f.rect = read_rect(v, path);
    if (const json* c = Reader::find(v, "count")) f.count = in_.integer(*c, join(path, "count"), 1);
    double diameter = 2.0 * scene_.small_radius;
    f.spacing = in_.optional_number(v, path, "spacing", static_cast<float>(diameter), kPositive);
    if (f.spacing < diameter)
      in_.fail(join(path, "spacing"), Reader::find(v, "spacing"),
               "must be >= 2 * small.radius = " + fmt(diameter) + ", or the particles would start overlapping");
    f.velocity = in_.optional_point(v, path, "velocity");
    f.jitter = in_.optional_number(v, path, "jitter", 0.0f, kUnitHalfOpen);
    f.seed = read_seed(v, path);
    return f;
  }

  std::vector<LargeFill> read_large(const json& v) {
    in_.object(v, "large", {"density", "particles", "fills"});
    scene_.large_density = in_.required_number(v, "large", "density", kPositive);
    if (const json* list = Reader::find(v, "particles")) {
      in_.array(*list, "large.particles", "particles [x, y, vx, vy, r]");
      check_room(in_, 0, list->size(), kMaxLarge, "large", "large.particles", list);
      for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string path = at("large.particles", i);
        auto [x, y, vx, vy, r] = in_.numbers<5>((*list)[i], path, "[x, y, vx, vy, r]");
        if (!(r > 0)) in_.fail(at(path, 4), &(*list)[i][4], "radius must be > 0");
        check_in_domain(x, y, path, (*list)[i]);
        scene_.large.push_back({x, y, vx, vy, r});
      }
    }
    std::vector<LargeFill> fills;
    std::uint64_t total = scene_.large.size();
    for_each_fill(v, "large", [&](const json& f, const std::string& path) {
      fills.push_back(read_large_fill(f, path));
      check_room(in_, total, fills.back().count, kMaxLarge, "large", join(path, "count"), &f["count"]);
      total += fills.back().count;
    });
    return fills;
  }

  LargeFill read_large_fill(const json& v, const std::string& path) const {
    in_.object(v, path, {"rect", "count", "radius", "seed", "velocity"});
    LargeFill f;
    f.spec = &v;
    f.path = path;
    f.rect = read_rect(v, path);
    f.count = in_.integer(in_.require(v, path, "count"), join(path, "count"), 1);
    const std::string rpath = join(path, "radius");
    const json& r = in_.require(v, path, "radius");
    if (r.is_array()) {
      auto [rmin, rmax] = in_.numbers<2>(r, rpath, "[rmin, rmax]");
      if (!(0 < rmin && rmin <= rmax)) in_.fail(rpath, &r, "must satisfy 0 < rmin <= rmax");
      f.rmin = rmin;
      f.rmax = rmax;
    } else if (r.is_number()) {
      f.rmin = f.rmax = in_.number(r, rpath, kPositive);
    } else {
      in_.fail(rpath, &r, "must be a number or an array of 2 numbers [rmin, rmax]");
    }
    for (double extent : {f.rect.width(), f.rect.height()})
      if (extent < 2 * f.rmax)
        in_.fail(join(path, "rect"), &v["rect"], "is too small for the radius: each side must be >= 2 * rmax = " + fmt(2 * f.rmax));
    f.velocity = in_.optional_point(v, path, "velocity");
    f.seed = read_seed(v, path);
    // Cheap bound so an absurd count fails at once instead of after a long search.
    double least_area = static_cast<double>(f.count) * std::numbers::pi * f.rmin * f.rmin;
    if (least_area > f.rect.width() * f.rect.height())
      in_.fail(join(path, "count"), &v["count"],
               "cannot fit: " + fmt_count(f.count) + " disks of radius >= " + fmt(f.rmin) + " cover more area than the rect");
    return f;
  }

  // --- shared pieces ------------------------------------------------------

  template <class F>
  void for_each_fill(const json& section, const std::string& section_path, F&& read_one) const {
    const json* fills = Reader::find(section, "fills");
    if (!fills) return;
    const std::string path = join(section_path, "fills");
    in_.array(*fills, path, "fill objects");
    for (std::size_t i = 0; i < fills->size(); ++i) read_one((*fills)[i], at(path, i));
  }

  // [x0, y0, x1, y1] with x0 < x1, y0 < y1, inside the domain.
  Rect read_rect(const json& fill, const std::string& fill_path) const {
    const std::string path = join(fill_path, "rect");
    const json& v = in_.require(fill, fill_path, "rect");
    auto [x0, y0, x1, y1] = in_.numbers<4>(v, path, "[x0, y0, x1, y1]");
    if (!(x0 < x1 && y0 < y1)) in_.fail(path, &v, "must have x0 < x1 and y0 < y1");
    const auto& lo = scene_.domain_min;
    const auto& hi = scene_.domain_max;
    if (x0 < lo[0] || y0 < lo[1] || x1 > hi[0] || y1 > hi[1])
      in_.fail(path, &v, "must lie inside the domain " + fmt_point(lo) + ".." + fmt_point(hi));
    return {x0, y0, x1, y1};
  }

  std::uint64_t read_seed(const json& fill, const std::string& fill_path) const {
    const json* s = Reader::find(fill, "seed");
    return s ? in_.integer(*s, join(fill_path, "seed"), 0) : 1;
  }

  void check_in_domain(float x, float y, const std::string& path, const json& value) const {
    const auto& lo = scene_.domain_min;
    const auto& hi = scene_.domain_max;
    if (x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1])
      in_.fail(path, &value, "center lies outside the domain " + fmt_point(lo) + ".." + fmt_point(hi));
  }

  Reader in_;
  Scene scene_;
  const json* fluid_solver_ = nullptr;  // small.fluid.solver, named in later refusals
};

}  // namespace

const char* body_shape_name(BodyShape shape) {
  switch (shape) {
    case BodyShape::box: return "box";
    case BodyShape::polygon: return "polygon";
    case BodyShape::circle: return "circle";
  }
  return "?";
}

const char* fluid_solver_name(FluidSolver solver) {
  switch (solver) {
    case FluidSolver::pbf: return "pbf";
    case FluidSolver::sph: return "sph";
  }
  return "?";
}

Scene parse_scene(const std::string& json_text, const std::string& source_name) {
  json root = parse_json(json_text, source_name);
  return SceneReader(source_name).read(root);
}

std::string read_scene_file(const std::string& path) {
  try {
    return read_bounded_file(path, kMaxSceneFileBytes, "the scene file");
  } catch (const FileReadError& e) {
    throw SceneError(path, "", "", e.what());
  }
}

Scene load_scene(const std::string& path) { return parse_scene(read_scene_file(path), path); }

}  // namespace hetsim
