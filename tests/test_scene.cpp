// Scene loading: every bad input gets an error naming file, field and value;
// good inputs expand deterministically and without overlaps (docs/scenes.md).

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/errors.h"
#include "host/scene.h"
#include "host/scene_json.h"

#ifndef HETSIM_SOURCE_DIR
#error "HETSIM_SOURCE_DIR must name the repository root"
#endif

namespace hetsim {
namespace {

using nlohmann::json;

const char* const kSource = "case.json";

// A small valid scene; each error case is an RFC 7386 merge patch on it
// (null deletes a key, arrays are replaced whole).
const char* const kBase = R"({
  "domain": {"min": [0, 0], "max": [1, 1]},
  "material": {"stiffness": 1e5, "restitution": 0.5},
  "small": {"radius": 0.01, "density": 1000, "particles": [[0.5, 0.5, 0, 0]]}
})";

std::string patched(const std::string& patch) {
  json scene = json::parse(kBase);
  scene.merge_patch(json::parse(patch));
  return scene.dump();
}

Scene parse_patched(const std::string& patch) { return parse_scene(patched(patch), kSource); }

std::string scene_path(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

bool disks_overlap(double ax, double ay, double ar, double bx, double by, double br) {
  double dx = ax - bx, dy = ay - by, rr = ar + br;
  return dx * dx + dy * dy < rr * rr;
}

// Small disks may touch up to float rounding of their lattice coordinates.
constexpr double kTouchSlack = 1e-6;

void expect_no_overlaps(const Scene& s) {
  for (std::size_t i = 0; i < s.large.size(); ++i)
    for (std::size_t j = i + 1; j < s.large.size(); ++j) {
      const auto &a = s.large[i], &b = s.large[j];
      ASSERT_FALSE(disks_overlap(a.x, a.y, a.radius, b.x, b.y, b.radius)) << "large " << i << " and " << j;
    }
  for (std::size_t i = 0; i < s.small.size(); ++i) {
    const auto& a = s.small[i];
    for (const auto& b : s.large)
      ASSERT_FALSE(disks_overlap(a.x, a.y, s.small_radius, b.x, b.y, b.radius)) << "small " << i << " hits a large";
    for (std::size_t j = i + 1; j < s.small.size(); ++j) {
      const auto& c = s.small[j];
      ASSERT_FALSE(disks_overlap(a.x, a.y, s.small_radius - kTouchSlack, c.x, c.y, s.small_radius - kTouchSlack))
          << "small " << i << " and " << j;
    }
  }
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// ---------------------------------------------------------------------------
// Bad inputs.

struct BadCase {
  const char* name;
  const char* patch;  // merge patch on kBase
  const char* field;  // expected SceneError::field()
  const char* value;  // expected SceneError::value() ("" when the field is missing)
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadScene : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScene, ErrorNamesFileFieldAndValue) {
  const BadCase& c = GetParam();
  try {
    parse_patched(c.patch);
    FAIL() << "no error for " << c.name;
  } catch (const SceneError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.file(), kSource);
    EXPECT_EQ(e.field(), c.field) << msg;
    EXPECT_EQ(e.value(), c.value) << msg;
    EXPECT_NE(msg.find(kSource), std::string::npos) << msg;
    if (*c.field) {
      EXPECT_NE(msg.find(std::string("'") + c.field + "'"), std::string::npos) << msg;
    }
    if (*c.value) {
      EXPECT_NE(msg.find(c.value), std::string::npos) << msg;
    }
  }
}

// A large disk of radius 0.03 at the middle of the unit domain.
#define ONE_LARGE R"("large": {"density": 500, "particles": [[0.5, 0.5, 0, 0, 0.03]]})"

const BadCase kBadCases[] = {
    // missing required fields
    {"missing_domain", R"({"domain": null})", "domain", ""},
    {"missing_domain_min", R"({"domain": {"min": null}})", "domain.min", ""},
    {"missing_material", R"({"material": null})", "material", ""},
    {"missing_stiffness", R"({"material": {"stiffness": null}})", "material.stiffness", ""},
    {"missing_restitution", R"({"material": {"restitution": null}})", "material.restitution", ""},
    {"missing_small_radius", R"({"small": {"radius": null}})", "small.radius", ""},
    {"missing_small_density", R"({"small": {"density": null}})", "small.density", ""},
    {"missing_large_density", R"({"large": {"particles": [[0.2, 0.2, 0, 0, 0.05]]}})", "large.density", ""},
    {"missing_segments", R"({"walls": [{}]})", "walls[0].segments", ""},
    {"missing_fill_rect", R"({"small": {"fills": [{"count": 1}]}})", "small.fills[0].rect", ""},
    {"missing_large_fill_count", R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "radius": 0.1}]}})",
     "large.fills[0].count", ""},
    {"missing_large_fill_radius", R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 1}]}})",
     "large.fills[0].radius", ""},
    // unknown fields
    {"unknown_top_level", R"({"colour": "red"})", "colour", R"("red")"},
    {"unknown_in_material", R"({"material": {"stiffnes": 1}})", "material.stiffnes", "1"},
    {"unknown_in_small", R"({"small": {"raduis": 1}})", "small.raduis", "1"},
    {"unknown_in_fill", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "cuont": 3}]}})", "small.fills[0].cuont", "3"},
    {"unknown_in_motion", R"({"walls": [{"segments": [[0, 0, 1, 0]], "motion": {"speed": 2}}]})",
     "walls[0].motion.speed", "2"},
    {"unknown_in_domain", R"({"domain": {"centre": [0, 0]}})", "domain.centre", "[0,0]"},
    // wrong types and shapes
    {"string_for_number", R"({"material": {"stiffness": "1e5"}})", "material.stiffness", R"("1e5")"},
    {"bool_for_number", R"({"material": {"friction": true}})", "material.friction", "true"},
    {"object_for_array", R"({"gravity": {"x": 0}})", "gravity", R"({"x":0})"},
    {"short_gravity", R"({"gravity": [0]})", "gravity", "[0]"},
    {"string_in_point", R"({"domain": {"min": [0, "0"]}})", "domain.min[1]", R"("0")"},
    {"array_for_object", R"({"small": [1]})", "small", "[1]"},
    {"object_for_particles", R"({"small": {"particles": {"a": 1}}})", "small.particles", R"({"a":1})"},
    {"short_particle", R"({"small": {"particles": [[0.5, 0.5, 0]]}})", "small.particles[0]", "[0.5,0.5,0]"},
    {"long_large_particle", R"({"large": {"density": 1, "particles": [[0.5, 0.5, 0, 0, 0.1, 9]]}})",
     "large.particles[0]", "[0.5,0.5,0,0,0.1,9]"},
    {"walls_not_array", R"({"walls": {"segments": []}})", "walls", R"({"segments":[]})"},
    {"short_segment", R"({"walls": [{"segments": [[0, 0, 1]]}]})", "walls[0].segments[0]", "[0,0,1]"},
    {"string_radius_range", R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 1, "radius": "big"}]}})",
     "large.fills[0].radius", R"("big")"},
    // not representable as a float
    {"gravity_1e39", R"({"gravity": [0, 1e39]})", "gravity[1]", "1e+39"},
    {"stiffness_minus_1e39", R"({"material": {"stiffness": -1e39}})", "material.stiffness", "-1e+39"},
    {"radius_underflows_to_zero", R"({"small": {"radius": 1e-50}})", "small.radius", "1e-50"},
    // ranges
    {"small_radius_zero", R"({"small": {"radius": 0}})", "small.radius", "0"},
    {"small_radius_negative", R"({"small": {"radius": -0.01}})", "small.radius", "-0.01"},
    {"small_density_zero", R"({"small": {"density": 0}})", "small.density", "0"},
    {"large_density_negative", R"({"large": {"density": -5, "particles": [[0.2, 0.2, 0, 0, 0.05]]}})", "large.density",
     "-5"},
    {"large_radius_zero", R"({"large": {"density": 1, "particles": [[0.2, 0.2, 0, 0, 0]]}})", "large.particles[0][4]",
     "0"},
    {"stiffness_zero", R"({"material": {"stiffness": 0}})", "material.stiffness", "0"},
    {"restitution_negative", R"({"material": {"restitution": -0.1}})", "material.restitution", "-0.1"},
    {"restitution_above_one", R"({"material": {"restitution": 1.5}})", "material.restitution", "1.5"},
    {"friction_negative", R"({"material": {"friction": -0.2}})", "material.friction", "-0.2"},
    {"dt_zero", R"({"dt": 0})", "dt", "0"},
    {"domain_min_equals_max", R"({"domain": {"max": [0, 1]}})", "domain.max", "[0,1]"},
    {"domain_min_above_max", R"({"domain": {"min": [0, 2]}})", "domain.max", "[1,1]"},
    {"small_outside_domain", R"({"small": {"particles": [[0.5, 0.5, 0, 0], [1.5, 0.5, 0, 0]]}})", "small.particles[1]",
     "[1.5,0.5,0,0]"},
    {"large_outside_domain", R"({"large": {"density": 1, "particles": [[0.5, -0.1, 0, 0, 0.05]]}})",
     "large.particles[0]", "[0.5,-0.1,0,0,0.05]"},
    // walls
    {"zero_length_segment",
     R"({"walls": [{"segments": [[0, 0, 1, 0]]}, {"segments": [[0, 0, 0, 1], [0, 1, 1, 1], [0.5, 0.5, 0.5, 0.5]]}]})",
     "walls[1].segments[2]", "[0.5,0.5,0.5,0.5]"},
    {"no_segments", R"({"walls": [{"segments": []}]})", "walls[0].segments", "[]"},
    {"rotation_with_period_zero",
     R"({"walls": [{"segments": [[0, 0, 1, 0]], "motion": {"rotation_amplitude_deg": 10, "period": 0}}]})",
     "walls[0].motion.period", "0"},
    {"translation_without_period",
     R"({"walls": [{"segments": [[0, 0, 1, 0]], "motion": {"translation_amplitude": [0.1, 0]}}]})",
     "walls[0].motion.period", ""},
    {"negative_period", R"({"walls": [{"segments": [[0, 0, 1, 0]], "motion": {"period": -1}}]})",
     "walls[0].motion.period", "-1"},
    // small fills (radius 0.01: default spacing 0.02, so [0, 0, 0.1, 0.1] holds 5 x 5)
    {"small_fill_too_many", R"({"small": {"fills": [{"rect": [0, 0, 0.1, 0.1], "count": 26}]}})",
     "small.fills[0].count", "26"},
    {"small_fill_blocked_by_large", R"({"small": {"fills": [{"rect": [0.4, 0.4, 0.6, 0.6], "count": 100}]}, )" ONE_LARGE "}",
     "small.fills[0].count", "100"},
    {"small_fill_huge_count", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "count": 1000000000000}]}})",
     "small.fills[0].count", "1000000000000"},
    {"small_fill_over_limit_without_count", R"({"small": {"radius": 1e-6, "fills": [{"rect": [0, 0, 1, 1]}]}})",
     "small.fills[0].rect", "[0,0,1,1]"},
    {"small_fill_holds_nothing", R"({"small": {"fills": [{"rect": [0, 0, 0.01, 0.01]}]}})", "small.fills[0].rect",
     "[0,0,0.01,0.01]"},
    {"spacing_below_diameter", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "spacing": 0.015}]}})",
     "small.fills[0].spacing", "0.015"},
    {"jitter_one", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "jitter": 1}]}})", "small.fills[0].jitter", "1"},
    {"jitter_negative", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "jitter": -0.1}]}})", "small.fills[0].jitter",
     "-0.1"},
    {"count_fraction", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "count": 2.5}]}})", "small.fills[0].count", "2.5"},
    {"count_with_decimal_point", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "count": 3.0}]}})",
     "small.fills[0].count", "3.0"},
    {"count_zero", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "count": 0}]}})", "small.fills[0].count", "0"},
    {"seed_negative", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "seed": -1}]}})", "small.fills[0].seed", "-1"},
    {"seed_beyond_64_bits", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "seed": 18446744073709551616}]}})",
     "small.fills[0].seed", "1.8446744073709552e+19"},
    {"seed_string", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "seed": "7"}]}})", "small.fills[0].seed", R"("7")"},
    {"rect_outside_domain", R"({"small": {"fills": [{"rect": [0.5, 0.5, 1.5, 1]}]}})", "small.fills[0].rect",
     "[0.5,0.5,1.5,1]"},
    {"rect_inverted", R"({"small": {"fills": [{"rect": [0.5, 0.5, 0.2, 1]}]}})", "small.fills[0].rect",
     "[0.5,0.5,0.2,1]"},
    // large fills
    {"large_fill_too_crowded",
     R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 300, "radius": 0.03}]}})",
     "large.fills[0].count", "300"},
    {"large_fill_area_exceeded",
     R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 1000, "radius": 0.03}]}})",
     "large.fills[0].count", "1000"},
    {"large_fill_rect_too_small",
     R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 0.05, 1], "count": 1, "radius": [0.01, 0.03]}]}})",
     "large.fills[0].rect", "[0,0,0.05,1]"},
    {"large_fill_radius_range_inverted",
     R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 1, "radius": [0.05, 0.02]}]}})",
     "large.fills[0].radius", "[0.05,0.02]"},
    {"large_fill_radius_zero",
     R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 1, "radius": 0}]}})",
     "large.fills[0].radius", "0"},
    {"large_total_over_limit",
     R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 6000000, "radius": 1e-5},
                                            {"rect": [0, 0, 1, 1], "count": 6000000, "radius": 1e-5}]}})",
     "large.fills[1].count", "6000000"},
    {"small_total_over_limit", R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "count": 100000001}]}})",
     "small.fills[0].count", "100000001"},
    // rigid bodies
    {"bodies_not_array", R"({"bodies": 3})", "bodies", "3"},
    {"body_unknown_shape", R"({"bodies": [{"shape": "star", "position": [0.2, 0.2], "density": 1}]})", "bodies[0].shape",
     R"("star")"},
    {"body_missing_density", R"({"bodies": [{"shape": "circle", "radius": 0.1, "position": [0.2, 0.2]}]})",
     "bodies[0].density", ""},
    {"body_missing_position", R"({"bodies": [{"shape": "circle", "radius": 0.1, "density": 1}]})", "bodies[0].position", ""},
    {"body_outside_domain", R"({"bodies": [{"shape": "circle", "radius": 0.1, "position": [2, 0.2], "density": 1}]})",
     "bodies[0].position", "[2,0.2]"},
    {"box_without_size", R"({"bodies": [{"shape": "box", "position": [0.2, 0.2], "density": 1}]})", "bodies[0].size", ""},
    {"box_too_thin", R"({"bodies": [{"shape": "box", "size": [0.1, 0.001], "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].size", "[0.1,0.001]"},
    {"box_with_radius", R"({"bodies": [{"shape": "box", "size": [0.1, 0.1], "radius": 1, "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].radius", "1"},
    {"circle_negative_radius", R"({"bodies": [{"shape": "circle", "radius": -1, "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].radius", "-1"},
    {"polygon_two_points", R"({"bodies": [{"shape": "polygon", "vertices": [[0, 0], [1, 0]], "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].vertices", "[[0,0],[1,0]]"},
    {"polygon_nine_points",
     R"({"bodies": [{"shape": "polygon", "vertices": [[0,0],[1,0],[2,1],[2,2],[1,3],[0,3],[-1,2],[-1,1],[-0.5,0.2]], "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].vertices", "[[0,0],[1,0],[2,1],[2,2],[1,3],[0,3],[-1,2],[-1,1],[-0.5,..."},
    {"polygon_not_convex",
     R"({"bodies": [{"shape": "polygon", "vertices": [[0, 0], [0.1, 0], [0.05, 0.02], [0.1, 0.1], [0, 0.1]], "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].vertices[2]", "[0.05,0.02]"},
    {"polygon_close_points",
     R"({"bodies": [{"shape": "polygon", "vertices": [[0, 0], [0.1, 0], [0.1, 0.001], [0, 0.1]], "position": [0.2, 0.2], "density": 1}]})",
     "bodies[0].vertices[2]", "[0.1,0.001]"},
    {"body_unknown_field", R"({"bodies": [{"shape": "circle", "radius": 0.1, "position": [0.2, 0.2], "density": 1, "mass": 2}]})",
     "bodies[0].mass", "2"},
    {"body_restitution_above_one",
     R"({"bodies": [{"shape": "circle", "radius": 0.1, "position": [0.2, 0.2], "density": 1, "restitution": 1.5}]})",
     "bodies[0].restitution", "1.5"},
    // the grains' neighbour lists
    {"neighbour_skin_negative", R"({"small": {"neighbour_skin": -0.1}})", "small.neighbour_skin", "-0.1"},
    {"neighbour_skin_above_two", R"({"small": {"neighbour_skin": 2.5}})", "small.neighbour_skin", "2.5"},
    {"neighbour_skin_too_thin", R"({"small": {"neighbour_skin": 0.0005}})", "small.neighbour_skin", "0.0005"},
    {"neighbour_skin_not_number", R"({"small": {"neighbour_skin": "wide"}})", "small.neighbour_skin", "\"wide\""},
    {"neighbour_skin_with_fluid", R"({"small": {"fluid": {}, "neighbour_skin": 0.4}})", "small.neighbour_skin",
     "0.4"},
    // the fluid material
    {"fluid_not_object", R"({"small": {"fluid": 3}})", "small.fluid", "3"},
    {"fluid_unknown_field", R"({"small": {"fluid": {"stiffnes": 1}}})", "small.fluid.stiffnes", "1"},
    // the sph solver: its fields, per-solver fields, its refusals
    {"sph_stiffness_zero", R"({"small": {"fluid": {"solver": "sph", "pressure_stiffness": 0}}})",
     "small.fluid.pressure_stiffness", "0"},
    {"sph_stiffness_negative", R"({"small": {"fluid": {"solver": "sph", "pressure_stiffness": -5}}})",
     "small.fluid.pressure_stiffness", "-5"},
    {"sph_stiffness_not_number", R"({"small": {"fluid": {"solver": "sph", "pressure_stiffness": "stiff"}}})",
     "small.fluid.pressure_stiffness", "\"stiff\""},
    {"sph_near_stiffness_negative", R"({"small": {"fluid": {"solver": "sph", "near_pressure_stiffness": -1}}})",
     "small.fluid.near_pressure_stiffness", "-1"},
    {"sph_viscosity_above_one", R"({"small": {"fluid": {"solver": "sph", "viscosity": 2}}})",
     "small.fluid.viscosity", "2"},
    {"sph_viscosity_negative", R"({"small": {"fluid": {"solver": "sph", "viscosity": -0.1}}})",
     "small.fluid.viscosity", "-0.1"},
    {"sph_with_iterations", R"({"small": {"fluid": {"solver": "sph", "iterations": 4}}})", "small.fluid.iterations",
     "4"},
    {"sph_with_relaxation", R"({"small": {"fluid": {"solver": "sph", "relaxation": 0.01}}})",
     "small.fluid.relaxation", "0.01"},
    {"pbf_with_pressure_stiffness", R"({"small": {"fluid": {"pressure_stiffness": 100}}})",
     "small.fluid.pressure_stiffness", "100"},
    {"pbf_with_near_pressure_stiffness", R"({"small": {"fluid": {"solver": "pbf", "near_pressure_stiffness": 1}}})",
     "small.fluid.near_pressure_stiffness", "1"},
    {"sph_with_large_particles", R"({"small": {"fluid": {"solver": "sph"}}, )" ONE_LARGE "}", "small.fluid.solver",
     "\"sph\""},
    {"sph_with_bodies",
     R"({"bodies": [{"shape": "circle", "radius": 0.1, "position": [0.2, 0.2], "density": 1}], "small": {"fluid": {"solver": "sph"}}})",
     "small.fluid.solver", "\"sph\""},
    {"fluid_solver_unknown", R"({"small": {"fluid": {"solver": "flip"}}})", "small.fluid.solver", "\"flip\""},
    {"fluid_solver_not_string", R"({"small": {"fluid": {"solver": 1}}})", "small.fluid.solver", "1"},
    {"fluid_rest_density_negative", R"({"small": {"fluid": {"rest_density": -1}}})", "small.fluid.rest_density", "-1"},
    {"fluid_smoothing_below_one", R"({"small": {"fluid": {"smoothing": 0.5}}})", "small.fluid.smoothing", "0.5"},
    {"fluid_smoothing_above_four", R"({"small": {"fluid": {"smoothing": 5}}})", "small.fluid.smoothing", "5"},
    {"fluid_iterations_zero", R"({"small": {"fluid": {"iterations": 0}}})", "small.fluid.iterations", "0"},
    {"fluid_iterations_too_many", R"({"small": {"fluid": {"iterations": 1000}}})", "small.fluid.iterations", "1000"},
    {"fluid_iterations_fraction", R"({"small": {"fluid": {"iterations": 2.5}}})", "small.fluid.iterations", "2.5"},
    {"fluid_viscosity_above_one", R"({"small": {"fluid": {"viscosity": 1.5}}})", "small.fluid.viscosity", "1.5"},
    {"fluid_relaxation_zero", R"({"small": {"fluid": {"relaxation": 0}}})", "small.fluid.relaxation", "0"},
    // nothing to simulate
    {"empty_scene", R"({"small": {"particles": null}})", "", ""},
    {"empty_particle_list", R"({"small": {"particles": []}})", "", ""},
};

INSTANTIATE_TEST_SUITE_P(Table, BadScene, ::testing::ValuesIn(kBadCases),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

// Errors from the JSON text itself: no field, the file named, the parser's words.
struct BadText {
  const char* name;
  const char* text;
  const char* expect;  // must appear in the message
};

TEST(BadSceneText, ParseErrorsNameTheFile) {
  const BadText cases[] = {
      {"nan_literal", R"({"domain": {"min": [NaN, 0], "max": [1, 1]}})", "line 1, column"},
      {"trailing_comma", "{\n  \"dt\": 0.1,\n}", "line 3, column"},
      {"empty_text", "", "invalid JSON"},
  };
  for (const BadText& c : cases) {
    SCOPED_TRACE(c.name);
    try {
      parse_scene(c.text, kSource);
      ADD_FAILURE() << "no error";
    } catch (const SceneError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(e.file(), kSource);
      EXPECT_EQ(e.field(), "");
      EXPECT_NE(msg.find(kSource), std::string::npos) << msg;
      EXPECT_NE(msg.find("invalid JSON"), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expect), std::string::npos) << msg;
    }
  }
}

// A number past a double stops the parser on it: its field is named.
TEST(BadSceneText, AnOverflowingNumberNamesItsField) {
  for (const auto& [text, field] : {std::pair{R"({"dt": 1e400})", "dt"},
                                    {R"({"small": {"particles": [[0.5, -1e999, 0, 0]]}})", "small.particles[0][1]"}}) {
    try {
      parse_scene(text, kSource);
      ADD_FAILURE() << text;
    } catch (const SceneError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find("number overflow"), std::string::npos) << e.what();
    }
  }
}

// A key holding control characters is escaped in the message, so it stays one line.
TEST(BadSceneText, AKeyWithANewlineGivesOneLine) {
  try {
    parse_scene("{\"a\\nb\\u0001\": 1}", kSource);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'a\\nb\\x01'"), std::string::npos) << e.what();
  }
}

TEST(BadSceneText, DuplicateKeysAreNamed) {
  const char* text = R"({"small": {"fills": [{"rect": [0, 0, 1, 1]}, {"rect": [0, 0, 1, 1], "seed": 1, "seed": 2}]}})";
  try {
    parse_scene(text, kSource);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "small.fills[1].seed");
    EXPECT_NE(std::string(e.what()).find("given twice"), std::string::npos) << e.what();
  }
}

TEST(BadSceneText, TopLevelMustBeAnObject) {
  try {
    parse_scene("[1, 2]", kSource);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "");
    EXPECT_EQ(e.value(), "[1,2]");
  }
}

TEST(BadSceneText, LongValuesAreShortened) {
  std::string particle = "[0.5, 0.5, 0";
  for (int i = 0; i < 40; ++i) particle += ", 0.123456";
  try {
    parse_patched(R"({"small": {"particles": [)" + particle + "]]}}");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "small.particles[0]");
    EXPECT_LE(e.value().size(), 60u);
    EXPECT_TRUE(e.value().ends_with("...")) << e.value();
  }
}

TEST(BadSceneText, MessagesSayWhatIsAllowed) {
  auto message = [](const char* patch) -> std::string {
    try {
      parse_patched(patch);
    } catch (const SceneError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message(R"({"material": {"restitution": 1.5}})").find("must be in [0, 1]"), std::string::npos);
  EXPECT_NE(message(R"({"small": {"radius": null}})").find("missing (required)"), std::string::npos);
  EXPECT_NE(message(R"({"small": {"raduis": 1}})").find("unknown field (expected one of: radius, density, fluid, neighbour_skin, particles, fills)"),
            std::string::npos);
  EXPECT_NE(message(R"({"gravity": [0, 1e39]})").find("does not fit in a 32-bit float"), std::string::npos);
  EXPECT_NE(message(R"({"small": {"fills": [{"rect": [0, 0, 0.1, 0.1], "count": 26}]}})").find("at most 25"),
            std::string::npos);
  EXPECT_NE(message(R"({"small": {"fills": [{"rect": [0, 0, 1, 1], "spacing": 0.015}]}})").find("overlapping"),
            std::string::npos);
  const std::string crowded =
      message(R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 300, "radius": 0.03}]}})");
  EXPECT_NE(crowded.find("placed only"), std::string::npos) << crowded;
  EXPECT_NE(crowded.find("of 300; the rect is too crowded"), std::string::npos) << crowded;
  const std::string blocked =
      message(R"({"small": {"fills": [{"rect": [0.4, 0.4, 0.6, 0.6], "count": 100}]}, )" ONE_LARGE "}");
  EXPECT_NE(blocked.find("holds only"), std::string::npos) << blocked;
  EXPECT_NE(blocked.find("after leaving room for large particles"), std::string::npos) << blocked;
  EXPECT_NE(message(R"({"small": {"particles": []}})").find("the scene has no particles"), std::string::npos);
}

// Issue 15, D1: nlohmann parses deep nesting without recursion, but printing
// the value for the message recursed once per level (a crash at ~2,700
// levels under ASan, exit 139 at 100,000 in a release build).
TEST(BadSceneText, DeepNestingIsRefusedBeforeAnythingRecurses) {
  auto nested = [](const std::string& open_prefix, int levels, const std::string& close_suffix) {
    return open_prefix + std::string(std::size_t(levels), '[') + std::string(std::size_t(levels), ']') + close_suffix;
  };
  try {
    parse_scene(nested("", 100000, ""), kSource);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.file(), kSource);
    EXPECT_NE(std::string(e.what()).find("nested more than 64 arrays or objects deep"), std::string::npos) << e.what();
  }
  // The root is level 1: 63 more levels parse (and fail as a bad gravity,
  // the value cut short), 64 more are refused, naming where.
  try {
    parse_scene(nested(R"({"gravity": )", 63, std::string(",") + (kBase + 1)), kSource);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "gravity");
    EXPECT_EQ(e.value(), std::string(57, '[') + "...");
  }
  try {
    parse_scene(nested(R"({"gravity": )", 64, std::string(",") + (kBase + 1)), kSource);
    FAIL();
  } catch (const SceneError& e) {
    std::string path = "gravity";
    for (int i = 0; i < 63; ++i) path += "[0]";
    EXPECT_EQ(e.field(), path);
    EXPECT_NE(std::string(e.what()).find("nested more than 64"), std::string::npos) << e.what();
  }
}

// The message's value text is bounded in depth and length for any json,
// however it was built (a tree built in code skips the parser's limit).
TEST(BadSceneText, ValueTextOfADeepTreeIsShortAndMatchesDump) {
  json deep = json::array();
  json* inner = &deep;
  for (int i = 0; i < 100000; ++i) inner = &inner->emplace_back(json::array());
  EXPECT_EQ(scene_detail::value_text(deep), std::string(57, '[') + "...");
  const json shallow = json::parse(R"({"a": [1, 2.5, "x\u00e9"], "b": {"c": null, "d": true}})");
  EXPECT_EQ(scene_detail::value_text(shallow), shallow.dump());
  const json wide = json::parse(R"([{"key": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22]}])");
  EXPECT_EQ(scene_detail::value_text(wide), wide.dump().substr(0, 57) + "...");
}

// Issue 15, D3: a small fill with a count walked every lattice point of its
// rect (here 2.5e9) when large particles or bodies covered them; it now
// stops after skipping 10,000,000.
TEST(BadSceneText, CoveredLatticeIsWalkedOnlyToTheBound) {
  const char* covers[] = {
      R"("large": {"density": 1, "particles": [[50, 50, 0, 0, 90]]})",
      R"("bodies": [{"shape": "box", "size": [100, 100], "position": [50, 50], "density": 1}])",
  };
  for (const char* cover : covers) {
    SCOPED_TRACE(cover);
    const std::string text = std::string(R"({"domain": {"min": [0, 0], "max": [100, 100]},
      "material": {"stiffness": 1e5, "restitution": 0.5},
      "small": {"radius": 0.001, "density": 1000, "fills": [{"rect": [0, 0, 100, 100], "count": 1}]}, )") +
                             cover + "}";
    const auto start = std::chrono::steady_clock::now();
    try {
      parse_scene(text, kSource);
      ADD_FAILURE() << "a covered fill was accepted";
    } catch (const SceneError& e) {
      EXPECT_EQ(e.field(), "small.fills[0].count");
      EXPECT_EQ(e.value(), "1");
      EXPECT_NE(std::string(e.what()).find("the rect holds only 0 particles at spacing 0.002 before 10,000,000 of its"),
                std::string::npos)
          << e.what();
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "[          ] covered fill refused in " << s << " s\n";
  }
}

// Issue 15, D4: a large fill under the area bound that jams failed only
// after ~160,000 particles had taken ever more tries each (minutes at the
// count limit); the fills now share 1,000,000 + 10 per particle tries.
TEST(BadSceneText, JammingLargeFillFailsWithinTheTryBudget) {
  const auto start = std::chrono::steady_clock::now();
  try {
    parse_scene(R"({"domain": {"min": [0, 0], "max": [100, 100]},
      "material": {"stiffness": 1, "restitution": 0.5},
      "large": {"density": 1, "fills": [{"rect": [0, 0, 100, 100], "count": 300000, "radius": 0.1}]}})",
                kSource);
    FAIL() << "a jamming fill was placed";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "large.fills[0].count");
    EXPECT_EQ(e.value(), "300000");
    EXPECT_NE(std::string(e.what()).find("used up their 1,000,000 + 10 per particle random tries"), std::string::npos)
        << e.what();
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[          ] jamming fill refused in " << s << " s\n";
}

// Issue 15 (a sibling of D3): every lattice point or try tested every body;
// bodies are now found through a grid of their bounding disks. 2,000 small
// boxes and a 250,000-point fill around them.
TEST(GoodScene, FillsAroundManyBodiesStayFast) {
  json scene = json::parse(R"({"domain": {"min": [0, 0], "max": [10, 10]},
    "material": {"stiffness": 1e5, "restitution": 0.5},
    "small": {"radius": 0.01, "density": 1000, "fills": [{"rect": [0, 0, 10, 10]}]}})");
  json bodies = json::array();
  for (int i = 0; i < 2000; ++i)
    bodies.push_back({{"shape", i % 2 ? "box" : "circle"}, {i % 2 ? "size" : "radius", i % 2 ? json{0.05, 0.05} : json(0.03)},
                      {"position", {0.1 + 0.2 * (i % 50), 0.1 + 0.2 * (i / 50)}}, {"angle_deg", 30}, {"density", 1}});
  scene["bodies"] = bodies;
  const auto start = std::chrono::steady_clock::now();
  const Scene s = parse_scene(scene.dump(), kSource);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[          ] 250,000 lattice points around 2,000 bodies in " << ms << " ms\n";
  EXPECT_LT(ms, 5000.0);  // 2,000 bodies tested at every point: ~5e8 tests
  // None overlaps a body's bounding disk by more than the body allows: the
  // circles exactly, the boxes (half-diagonal 0.0354) by their inner disk.
  ASSERT_GT(s.small.size(), 100000u);
  for (const SmallParticle& p : s.small)
    for (const RigidBody& b : s.bodies) {
      const double d = std::hypot(double(p.x) - b.position[0], double(p.y) - b.position[1]);
      ASSERT_GE(d, s.small_radius + (b.shape == BodyShape::circle ? b.radius : 0.025f) - 1e-6);
    }
}

TEST(LoadScene, MissingFileIsNamed) {
  const std::string path = "/nonexistent/dir/no_such_scene.json";
  try {
    load_scene(path);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.field(), "");
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
}

TEST(LoadScene, DirectoryIsUnreadable) {
  const std::string path = std::string(HETSIM_SOURCE_DIR) + "/scenes";
  EXPECT_THROW(load_scene(path), SceneError);
}

TEST(LoadScene, SyntaxErrorNamesFileAndPosition) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "hetsim_test_scene_syntax.json";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("{\n  \"domain\": {\"min\": [0, 0] \"max\": [1, 1]}\n}\n", f);
    std::fclose(f);
  }
  try {
    load_scene(path.string());
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_NE(std::string(e.what()).find("line 2, column"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

// ---------------------------------------------------------------------------
// Good inputs.

TEST(GoodScene, ExplicitValuesLandInOrder) {
  const Scene s = parse_scene(R"({
    "domain": {"min": [-1, -2], "max": [3, 4]},
    "gravity": [0.5, -9.81],
    "dt": 1e-4,
    "material": {"stiffness": 2e5, "restitution": 0.25, "friction": 0.3},
    "walls": [{"segments": [[-1, -2, 3, -2], [3, -2, 3, 4]]}],
    "small": {"radius": 0.01, "density": 900, "particles": [[0.1, 0.2, 0.3, 0.4], [0.5, 0.6, -0.7, -0.8]]},
    "large": {"density": 700, "particles": [[1.1, 1.2, 1.3, 1.4, 0.15], [-0.5, 3.5, 0, 0, 0.05]]}
  })",
                              "explicit.json");
  EXPECT_EQ(s.source, "explicit.json");
  EXPECT_EQ(s.domain_min, (std::array<float, 2>{-1.0f, -2.0f}));
  EXPECT_EQ(s.domain_max, (std::array<float, 2>{3.0f, 4.0f}));
  EXPECT_EQ(s.gravity, (std::array<float, 2>{0.5f, -9.81f}));
  ASSERT_TRUE(s.dt.has_value());
  EXPECT_EQ(*s.dt, 1e-4f);
  EXPECT_EQ(s.material.stiffness, 2e5f);
  EXPECT_EQ(s.material.restitution, 0.25f);
  EXPECT_EQ(s.material.friction, 0.3f);
  ASSERT_EQ(s.walls.size(), 1u);
  ASSERT_EQ(s.walls[0].segments.size(), 2u);
  EXPECT_EQ(s.walls[0].segments[1].a, (std::array<float, 2>{3.0f, -2.0f}));
  EXPECT_EQ(s.walls[0].segments[1].b, (std::array<float, 2>{3.0f, 4.0f}));
  EXPECT_FALSE(s.walls[0].motion.has_value());
  EXPECT_EQ(s.small_radius, 0.01f);
  EXPECT_EQ(s.small_density, 900.0f);
  ASSERT_EQ(s.small.size(), 2u);
  EXPECT_EQ(s.small[0].x, 0.1f);
  EXPECT_EQ(s.small[0].y, 0.2f);
  EXPECT_EQ(s.small[0].vx, 0.3f);
  EXPECT_EQ(s.small[0].vy, 0.4f);
  EXPECT_EQ(s.small[1].x, 0.5f);
  EXPECT_EQ(s.small[1].vy, -0.8f);
  EXPECT_EQ(s.large_density, 700.0f);
  ASSERT_EQ(s.large.size(), 2u);
  EXPECT_EQ(s.large[0].x, 1.1f);
  EXPECT_EQ(s.large[0].y, 1.2f);
  EXPECT_EQ(s.large[0].vx, 1.3f);
  EXPECT_EQ(s.large[0].vy, 1.4f);
  EXPECT_EQ(s.large[0].radius, 0.15f);
  EXPECT_EQ(s.large[1].x, -0.5f);
  EXPECT_EQ(s.large[1].radius, 0.05f);
}

TEST(GoodScene, DefaultsApply) {
  const Scene s = parse_scene(R"({
    "domain": {"min": [0, 0], "max": [1, 1]},
    "material": {"stiffness": 1, "restitution": 1},
    "large": {"density": 1, "particles": [[0.5, 0.5, 0, 0, 0.1]]}
  })",
                              kSource);
  EXPECT_EQ(s.gravity, (std::array<float, 2>{0.0f, 0.0f}));
  EXPECT_FALSE(s.dt.has_value());
  EXPECT_EQ(s.material.friction, 0.0f);
  EXPECT_TRUE(s.walls.empty());
  EXPECT_EQ(s.small_radius, 0.0f);
  EXPECT_EQ(s.small_density, 0.0f);
  EXPECT_TRUE(s.small.empty());
}

TEST(GoodScene, MotionDegreesBecomeRadians) {
  const Scene s = parse_patched(R"({"walls": [
    {"segments": [[0, 0, 1, 0]],
     "motion": {"pivot": [0.5, 0.25], "velocity": [0.1, -0.2], "angular_velocity_deg": 90,
                "translation_amplitude": [0.01, 0.02], "rotation_amplitude_deg": 15, "period": 4, "phase_deg": 180}},
    {"segments": [[0, 1, 1, 1]], "motion": {}}]})");
  ASSERT_EQ(s.walls.size(), 2u);
  ASSERT_TRUE(s.walls[0].motion.has_value());
  const WallMotion& m = *s.walls[0].motion;
  EXPECT_EQ(m.pivot, (std::array<float, 2>{0.5f, 0.25f}));
  EXPECT_EQ(m.velocity, (std::array<float, 2>{0.1f, -0.2f}));
  EXPECT_FLOAT_EQ(m.angular_velocity, std::numbers::pi_v<float> / 2);
  EXPECT_EQ(m.translation_amplitude, (std::array<float, 2>{0.01f, 0.02f}));
  EXPECT_FLOAT_EQ(m.rotation_amplitude, 15 * std::numbers::pi_v<float> / 180);
  EXPECT_EQ(m.period, 4.0f);
  EXPECT_FLOAT_EQ(m.phase, std::numbers::pi_v<float>);
  ASSERT_TRUE(s.walls[1].motion.has_value());
  EXPECT_EQ(s.walls[1].motion->rotation_amplitude, 0.0f);
  EXPECT_EQ(s.walls[1].motion->period, 0.0f);
}

TEST(GoodScene, SmallFillFollowsTheLattice) {
  // radius 0.01, default spacing 0.02: 5 x 5 centers at 0.01, 0.03, ..., 0.09.
  const Scene s = parse_patched(R"({"small": {"fills": [
    {"rect": [0, 0, 0.1, 0.1], "velocity": [1, 2]},
    {"rect": [0.5, 0.5, 0.9, 0.9], "count": 7, "spacing": 0.05}]}})");
  ASSERT_EQ(s.small.size(), 1u + 25u + 7u);
  EXPECT_EQ(s.small[0].x, 0.5f);  // explicit first
  EXPECT_FLOAT_EQ(s.small[1].x, 0.01f);
  EXPECT_FLOAT_EQ(s.small[1].y, 0.01f);
  EXPECT_FLOAT_EQ(s.small[2].x, 0.03f);  // row-major: x steps first
  EXPECT_FLOAT_EQ(s.small[2].y, 0.01f);
  EXPECT_FLOAT_EQ(s.small[6].x, 0.01f);  // second row
  EXPECT_FLOAT_EQ(s.small[6].y, 0.03f);
  EXPECT_FLOAT_EQ(s.small[25].x, 0.09f);
  EXPECT_FLOAT_EQ(s.small[25].y, 0.09f);
  EXPECT_EQ(s.small[1].vx, 1.0f);
  EXPECT_EQ(s.small[1].vy, 2.0f);
  // second fill: spacing 0.05 in a 0.4 wide rect: 8 per row (0.525 .. 0.875), take 7
  EXPECT_FLOAT_EQ(s.small[26].x, 0.525f);
  EXPECT_FLOAT_EQ(s.small[32].x, 0.825f);
  EXPECT_FLOAT_EQ(s.small[32].y, 0.525f);
  EXPECT_EQ(s.small[26].vx, 0.0f);
}

TEST(GoodScene, SmallFillSkipsLargeParticles) {
  const Scene s = parse_patched(R"({"small": {"particles": null, "fills": [{"rect": [0.4, 0.4, 0.6, 0.6]}]}, )" ONE_LARGE
                                "}");
  // 10 x 10 lattice minus the points within 0.04 of the center.
  EXPECT_LT(s.small.size(), 100u);
  EXPECT_GT(s.small.size(), 80u);
  expect_no_overlaps(s);
}

TEST(GoodScene, FillsLeaveBodiesFreeAndPolygonsTurnCounterClockwise) {
  const Scene s = parse_patched(R"({"small": {"particles": null, "fills": [{"rect": [0, 0, 1, 1]}]},
    "bodies": [{"shape": "polygon", "vertices": [[0, 0.1], [0.1, -0.1], [-0.1, -0.1]], "position": [0.3, 0.3], "density": 1},
               {"shape": "circle", "radius": 0.1, "position": [0.7, 0.7], "density": 1}]})");
  ASSERT_EQ(s.bodies.size(), 2u);
  const auto& v = s.bodies[0].vertices;  // given clockwise
  const double area2 = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
  EXPECT_GT(area2, 0.0);
  std::size_t near_circle = 0;
  for (const auto& p : s.small) {
    EXPECT_GE(std::hypot(p.x - 0.7, p.y - 0.7), 0.1 + 0.01 - 1e-6);
    EXPECT_FALSE(p.x > 0.29 && p.x < 0.31 && p.y > 0.25 && p.y < 0.35) << "inside the triangle";
    near_circle += std::hypot(p.x - 0.7, p.y - 0.7) < 0.13;
  }
  EXPECT_GT(near_circle, 5u);  // the fill reaches up to the body
  EXPECT_LT(s.small.size(), 2500u);
}

TEST(GoodScene, LargeFillCountsRadiiAndNoOverlaps) {
  const Scene s = parse_patched(R"({"small": null, "large": {"density": 1, "particles": [[0.5, 0.5, 0, 0, 0.1]], "fills": [
    {"rect": [0.1, 0.1, 0.9, 0.9], "count": 150, "radius": [0.01, 0.03], "velocity": [0, -1]}]}})");
  ASSERT_EQ(s.large.size(), 151u);
  EXPECT_EQ(s.large[0].radius, 0.1f);  // explicit first
  for (std::size_t i = 1; i < s.large.size(); ++i) {
    const LargeParticle& p = s.large[i];
    EXPECT_GE(p.radius, 0.01f);
    EXPECT_LE(p.radius, 0.03f);
    EXPECT_GE(p.x - p.radius, 0.1f - 1e-6f);
    EXPECT_LE(p.x + p.radius, 0.9f + 1e-6f);
    EXPECT_GE(p.y - p.radius, 0.1f - 1e-6f);
    EXPECT_LE(p.y + p.radius, 0.9f + 1e-6f);
    EXPECT_EQ(p.vy, -1.0f);
  }
  expect_no_overlaps(s);
}

TEST(GoodScene, SingleRadiusLargeFill) {
  const Scene s =
      parse_patched(R"({"large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 20, "radius": 0.02}]}})");
  ASSERT_EQ(s.large.size(), 20u);
  for (const LargeParticle& p : s.large) EXPECT_EQ(p.radius, 0.02f);
}

TEST(GoodScene, JitterMovesPointsWithoutOverlap) {
  const Scene s = parse_patched(R"({"small": {"particles": null, "fills": [
    {"rect": [0, 0, 1, 1], "count": 1300, "spacing": 0.025, "jitter": 0.95}]},
    "large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 8, "radius": [0.03, 0.06]}]}})");
  ASSERT_EQ(s.small.size(), 1300u);
  int moved = 0;
  for (const SmallParticle& p : s.small) {
    // off-lattice by more than rounding, yet inside the rect
    double fx = std::fmod(p.x - 0.0125, 0.025), fy = std::fmod(p.y - 0.0125, 0.025);
    moved += (std::fabs(fx) > 1e-5 && std::fabs(fx - 0.025) > 1e-5) || (std::fabs(fy) > 1e-5 && std::fabs(fy - 0.025) > 1e-5);
    EXPECT_GE(p.x, 0.01f - 1e-6f);
    EXPECT_LE(p.x, 0.99f + 1e-6f);
    EXPECT_GE(p.y, 0.01f - 1e-6f);
    EXPECT_LE(p.y, 0.99f + 1e-6f);
  }
  EXPECT_GT(moved, 1200);
  expect_no_overlaps(s);
}

// Two jittered small fills around 20 large disks, every fill with `seed`.
Scene parse_with_seed(int seed) {
  json patch = json::parse(R"({"small": {"fills": [
      {"rect": [0, 0, 0.5, 1], "count": 300, "jitter": 0.5, "spacing": 0.03},
      {"rect": [0.5, 0, 1, 1], "count": 300, "jitter": 0.5, "spacing": 0.03}]},
    "large": {"density": 1, "fills": [{"rect": [0, 0, 1, 1], "count": 20, "radius": [0.02, 0.04]}]}})");
  for (json* fills : {&patch["small"]["fills"], &patch["large"]["fills"]})
    for (json& fill : *fills) fill["seed"] = seed;
  return parse_patched(patch.dump());
}

TEST(GoodScene, FillsAreDeterministic) {
  const Scene a = parse_with_seed(3), b = parse_with_seed(3);
  ASSERT_EQ(a.small.size(), 601u);
  ASSERT_EQ(a.large.size(), 20u);
  EXPECT_TRUE(same_bytes(a.small, b.small));
  EXPECT_TRUE(same_bytes(a.large, b.large));
}

TEST(GoodScene, DifferentSeedsGiveDifferentLayouts) {
  const Scene a = parse_with_seed(3), c = parse_with_seed(4);
  EXPECT_FALSE(same_bytes(a.large, c.large));
  EXPECT_FALSE(same_bytes(a.small, c.small));
}

TEST(GoodScene, FillsWithTheSameSeedDiffer) {
  // Two identical fills, shifted by 0.5 in x: the same seed must not give the
  // same jitter, nor the same large layout.
  const Scene s = parse_patched(R"({"small": {"particles": null, "fills": [
      {"rect": [0, 0, 0.5, 1], "count": 200, "jitter": 0.5, "spacing": 0.03},
      {"rect": [0.5, 0, 1, 1], "count": 200, "jitter": 0.5, "spacing": 0.03}]},
    "large": {"density": 1, "fills": [{"rect": [0, 0.6, 0.5, 1], "count": 5, "radius": 0.01},
                                      {"rect": [0.5, 0.6, 1, 1], "count": 5, "radius": 0.01}]}})");
  ASSERT_EQ(s.small.size(), 400u);
  ASSERT_EQ(s.large.size(), 10u);
  int same_small = 0, same_large = 0;
  for (std::size_t i = 0; i < 200; ++i) same_small += s.small[i].y == s.small[200 + i].y;
  for (std::size_t i = 0; i < 5; ++i) same_large += s.large[i].y == s.large[5 + i].y;
  EXPECT_LT(same_small, 20);
  EXPECT_EQ(same_large, 0);
}

// FNV-1a over the expanded particles: pins the fill algorithms and the random
// streams, so a scene file keeps meaning the same particles on every platform
// and across releases. Update only on a deliberate, documented change.
template <class T>
std::uint64_t fnv1a(const std::vector<T>& v, std::uint64_t h = 0xcbf29ce484222325ull) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t i = 0; i < v.size() * sizeof(T); ++i) h = (h ^ bytes[i]) * 0x100000001b3ull;
  return h;
}

TEST(GoodScene, FillsMatchGoldenBytes) {
  const Scene s = parse_with_seed(3);
  EXPECT_EQ(fnv1a(s.large), 0xf40a49cd65adc440ull) << std::hex << fnv1a(s.large);
  EXPECT_EQ(fnv1a(s.small), 0x8e61c12a50541945ull) << std::hex << fnv1a(s.small);
}

TEST(GoodScene, HugeLargeFillIsFast) {
  const auto start = std::chrono::steady_clock::now();
  const Scene s = parse_scene(R"({
    "domain": {"min": [0, 0], "max": [10, 10]},
    "material": {"stiffness": 1, "restitution": 0.5},
    "large": {"density": 1, "fills": [{"rect": [0, 0, 10, 10], "count": 20000, "radius": [0.01, 0.03]}]}
  })",
                              kSource);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(s.large.size(), 20000u);
  std::cout << "[          ] 20,000 large particles placed in " << ms << " ms\n";
}

// ---------------------------------------------------------------------------
// The repository's scenes.

TEST(RepoScenes, HeadOn) {
  const Scene s = load_scene(scene_path("head_on.json"));
  ASSERT_EQ(s.large.size(), 2u);
  EXPECT_TRUE(s.small.empty());
  EXPECT_EQ(s.large[0].vx, 1.0f);
  EXPECT_EQ(s.large[1].vx, -1.0f);
  EXPECT_EQ(s.large[0].radius, 0.05f);
  EXPECT_EQ(s.material.restitution, 0.8f);
  EXPECT_EQ(s.gravity, (std::array<float, 2>{0.0f, 0.0f}));
  expect_no_overlaps(s);
}

TEST(RepoScenes, SettlingColumn) {
  const Scene s = load_scene(scene_path("settling_column.json"));
  ASSERT_EQ(s.small.size(), 3000u);
  ASSERT_EQ(s.walls.size(), 1u);
  EXPECT_EQ(s.walls[0].segments.size(), 4u);
  EXPECT_FALSE(s.walls[0].motion.has_value());
  for (const SmallParticle& p : s.small) {  // inside the box
    EXPECT_GT(p.x - s.small_radius, -0.25f);
    EXPECT_LT(p.x + s.small_radius, 0.25f);
    EXPECT_GT(p.y - s.small_radius, 0.0f);
    EXPECT_LT(p.y + s.small_radius, 1.5f);
  }
  expect_no_overlaps(s);
}

TEST(RepoScenes, Wavemachine) {
  const std::string path = scene_path("wavemachine.json");
  const auto start = std::chrono::steady_clock::now();
  const Scene s = load_scene(path);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[          ] wavemachine.json loaded in " << ms << " ms\n";
  ASSERT_EQ(s.small.size(), 50000u);
  ASSERT_EQ(s.large.size(), 512u);
  for (const LargeParticle& p : s.large) {
    EXPECT_GE(p.radius, 0.02f);
    EXPECT_LE(p.radius, 0.05f);
  }
  ASSERT_EQ(s.walls.size(), 1u);
  ASSERT_TRUE(s.walls[0].motion.has_value());
  EXPECT_FLOAT_EQ(s.walls[0].motion->rotation_amplitude, 15 * std::numbers::pi_v<float> / 180);
  EXPECT_EQ(s.walls[0].motion->period, 4.0f);
  for (const SmallParticle& p : s.small) {  // inside the tank
    ASSERT_GT(p.x - s.small_radius, -3.0f);
    ASSERT_LT(p.x + s.small_radius, 3.0f);
    ASSERT_GT(p.y - s.small_radius, -1.5f);
    ASSERT_LT(p.y + s.small_radius, 1.5f);
  }
  // Small against large (all pairs) and large against large; small against
  // small holds by the lattice construction, checked in smaller tests.
  for (const SmallParticle& a : s.small)
    for (const LargeParticle& b : s.large)
      ASSERT_FALSE(disks_overlap(a.x, a.y, s.small_radius, b.x, b.y, b.radius));
  Scene large_only = s;
  large_only.small.clear();
  expect_no_overlaps(large_only);
}

}  // namespace
}  // namespace hetsim
