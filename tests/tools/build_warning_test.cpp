// pmstream-build's warning when the base mesh stays much larger than asked for
// (check_simplification, server/precompute/build_report.h): the rule in process, and the real
// executable on a mesh of many separate cubes, on tiny and thin parts and on the bundled
// sample.
#include "server/precompute/build_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "test_meshes.h"
#include "tools/tool_runner.h"

namespace pm::test {
namespace {

using nlohmann::json;

const std::string kBuild = PM_BUILD_EXE;

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name();
}

// An OBJ of n separate unit cubes (12 faces each, 6 n faces) with a cube's gap between them.
std::string separate_cubes_obj(int n) {
  std::ostringstream out;
  for (int i = 0; i < n; ++i) {
    const int x = 2 * (i % 10), y = 2 * (i / 10 % 10), z = 2 * (i / 100);
    for (int k = 0; k < 8; ++k) {
      out << "v " << x + (k & 1) << " " << y + (k >> 1 & 1) << " " << z + (k >> 2) << "\n";
    }
    // Corner k at (k & 1, k >> 1 & 1, k >> 2), faces counter-clockwise seen from outside.
    static const int kFaces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},
                                      {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},
                                      {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
    for (const auto& f : kFaces) {
      out << "f " << 8 * i + f[0] + 1 << " " << 8 * i + f[1] + 1 << " " << 8 * i + f[2] + 1 << "\n";
    }
  }
  return out.str();
}

// An OBJ of a unit sphere and `count` spheres of radius `radius` beside it (80 faces each).
std::string sphere_with_tiny_spheres_obj(int count, double radius) {
  std::ostringstream out;
  out.precision(9);
  uint32_t next = 1;
  auto sphere = [&](double cx, double r, int rings, int segments) {
    const double pi = 3.14159265358979323846;
    const uint32_t north = next++;
    out << "v " << cx << " 0 " << r << "\n";
    for (int i = 1; i < rings; ++i) {
      for (int j = 0; j < segments; ++j) {
        const double t = pi * i / rings, p = 2 * pi * j / segments;
        out << "v " << cx + r * std::sin(t) * std::cos(p) << " " << r * std::sin(t) * std::sin(p)
            << " " << r * std::cos(t) << "\n";
        ++next;
      }
    }
    const uint32_t south = next++;
    out << "v " << cx << " 0 " << -r << "\n";
    auto id = [&](int i, int j) { return north + 1 + uint32_t((i - 1) * segments + j % segments); };
    auto face = [&](uint32_t a, uint32_t b, uint32_t c) {
      out << "f " << a << " " << b << " " << c << "\n";
    };
    for (int j = 0; j < segments; ++j) face(north, id(1, j), id(1, j + 1));
    for (int i = 1; i + 1 < rings; ++i) {
      for (int j = 0; j < segments; ++j) {
        face(id(i, j), id(i + 1, j), id(i + 1, j + 1));
        face(id(i, j), id(i + 1, j + 1), id(i, j + 1));
      }
    }
    for (int j = 0; j < segments; ++j) face(id(rings - 1, j), south, id(rings - 1, j + 1));
  };
  sphere(0, 1, 40, 80);
  for (int k = 0; k < count; ++k) sphere(2 + 0.01 * k, radius, 6, 8);
  return out.str();
}

// An OBJ of a flat strip, 1 long and `width` wide, of 3 x 999 quads (5994 faces): at 14 bits
// a width under the grid step puts all its vertices on one grid line.
std::string thin_strip_obj(double width) {
  std::ostringstream out;
  out.precision(9);
  constexpr int kColumns = 1000, kRows = 4;
  for (int j = 0; j < kRows; ++j) {
    for (int i = 0; i < kColumns; ++i) {
      out << "v " << double(i) / (kColumns - 1) << " " << width * j / (kRows - 1) << " 0\n";
    }
  }
  for (int j = 0; j + 1 < kRows; ++j) {
    for (int i = 0; i + 1 < kColumns; ++i) {
      const int a = j * kColumns + i + 1, b = a + 1, c = a + kColumns, d = c + 1;
      out << "f " << a << " " << b << " " << d << "\nf " << a << " " << d << " " << c << "\n";
    }
  }
  return out.str();
}

json parse_json(const std::string& text) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << "not one JSON object: " << text;
  return j;
}

bool has_cause(const json& j, const std::string& cause) {
  for (const json& c : j["warning_causes"]) {
    if (c == cause) return true;
  }
  return false;
}

class BuildWarningTest : public ::testing::Test {
 protected:
  BuildWarningTest() : dir_(test_name()) {}
  RunResult build(std::vector<std::string> args) { return run_tool(kBuild, args, dir_); }
  std::string file(const std::string& name) const { return dir_.file(name); }
  ScratchDir dir_;
};

TEST_F(BuildWarningTest, ManySeparateCubesWarnWithTheCauseAndNumbers) {
  const std::string in = file("cubes.obj");
  write_text(in, separate_cubes_obj(500));
  const RunResult r = build({in, "-o", file("cubes.pm")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("warning: the base mesh keeps 2000 of 6000 faces (33 %"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("500 of 500 components are closed and at their minimum of 4 faces each "
                       "(2000 faces)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("hint:    separate parts never merge"), std::string::npos) << r.out;
  // Not the cause here: the hint for parts too small for the grid.
  EXPECT_EQ(r.out.find("--bits"), std::string::npos) << r.out;

  const RunResult rj = build({in, "-o", file("cubes.pm"), "--json"});
  ASSERT_EQ(rj.exit_code, 0) << rj.err;
  const json j = parse_json(rj.out);
  EXPECT_EQ(j["poor_simplification"], true);
  EXPECT_TRUE(has_cause(j, "components_at_minimum")) << j["warning_causes"];
  EXPECT_EQ(j["components"]["count"], 500);
  EXPECT_EQ(j["components"]["closed"], 500);
  EXPECT_EQ(j["components"]["closed_at_minimum"], 500);
  EXPECT_GT(j["rejected"]["wing"].get<uint32_t>(), 0u);
  EXPECT_NE(j["warning"].get<std::string>().find("2000 of 6000 faces"), std::string::npos);
  EXPECT_NEAR(j["base_face_share"].get<double>(), 1.0 / 3, 1e-9);
}

TEST_F(BuildWarningTest, TinyPartsWarnAndHintAtMoreBitsWhichHelps) {
  // 100 spheres about 3 grid steps across at 14 bits, next to a large one.
  const std::string in = file("tiny.obj");
  write_text(in, sphere_with_tiny_spheres_obj(100, 0.0004));
  const RunResult rj = build({in, "-o", file("tiny.pm"), "--json"});
  ASSERT_EQ(rj.exit_code, 0) << rj.err;
  const json j = parse_json(rj.out);
  EXPECT_EQ(j["poor_simplification"], true) << rj.out;
  EXPECT_TRUE(has_cause(j, "small_components")) << j["warning_causes"];
  EXPECT_FALSE(has_cause(j, "components_at_minimum")) << j["warning_causes"];
  EXPECT_NE(j["warning_hint"].get<std::string>().find("more --bits (now 14"), std::string::npos)
      << j["warning_hint"];
  EXPECT_GT(j["components"]["small"].get<uint32_t>(), 50u);
  // With a finer grid the tiny spheres simplify, and there is nothing to warn about.
  const RunResult fine = build({in, "-o", file("tiny.pm"), "--json", "--bits", "18"});
  ASSERT_EQ(fine.exit_code, 0) << fine.err;
  const json jf = parse_json(fine.out);
  EXPECT_EQ(jf["poor_simplification"], false) << fine.out;
  EXPECT_LT(jf["base_faces"].get<uint32_t>(), j["base_faces"].get<uint32_t>() / 2);
}

TEST_F(BuildWarningTest, ThinPartsWarnAndHintAtMoreBitsWhichHelps) {
  // 1e-5 wide: a sixth of a grid step at 14 bits, 168 steps at 24.
  const std::string in = file("thin.obj");
  write_text(in, thin_strip_obj(1e-5));
  const RunResult rj = build({in, "-o", file("thin.pm"), "--json"});
  ASSERT_EQ(rj.exit_code, 0) << rj.err;
  const json j = parse_json(rj.out);
  EXPECT_EQ(j["poor_simplification"], true) << rj.out;
  EXPECT_TRUE(has_cause(j, "zero_area_faces")) << j["warning_causes"];
  const std::string hint = j["warning_hint"];
  EXPECT_NE(hint.find("more --bits (now 14, up to 24) gives thin parts"), std::string::npos)
      << hint;
  const RunResult fine = build({in, "-o", file("thin.pm"), "--json", "--bits", "24"});
  ASSERT_EQ(fine.exit_code, 0) << fine.err;
  const json jf = parse_json(fine.out);
  EXPECT_EQ(jf["poor_simplification"], false) << fine.out;
  EXPECT_LT(jf["base_faces"].get<uint32_t>(), j["base_faces"].get<uint32_t>() / 10);
}

TEST_F(BuildWarningTest, SampleBuildsWithoutWarning) {
  const RunResult r = build({sample_path(), "-o", file("bunny.pm")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("components  1 (1 closed)"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("hint"), std::string::npos) << r.out;
  const RunResult rj = build({sample_path(), "-o", file("bunny.pm"), "--json"});
  ASSERT_EQ(rj.exit_code, 0) << rj.err;
  const json j = parse_json(rj.out);
  EXPECT_EQ(j["poor_simplification"], false);
  EXPECT_EQ(j["warning"], "");
  EXPECT_TRUE(j["warning_causes"].empty());
  EXPECT_EQ(j["components"]["count"], 1);
}

// The rule itself, on reports made up around its edges.
TEST(CheckSimplificationTest, WarnsOnlyAboveTheTargetAndTheThresholds) {
  PrecomputeReport r;
  r.clean.output_faces = 10000;
  r.base_faces_asked = 128;
  r.base_faces = 128;
  EXPECT_FALSE(check_simplification(r, 14).poor);  // reached the target
  r.base_faces = 8 * 128;
  EXPECT_FALSE(check_simplification(r, 14).poor);  // 8x the target, 10 %: not yet
  r.base_faces = 8 * 128 + 1;
  EXPECT_TRUE(check_simplification(r, 14).poor);   // over 8x the target
  r.base_faces_asked = 0;                          // as few as possible: only the share counts
  EXPECT_FALSE(check_simplification(r, 14).poor);
  r.base_faces = 2501;
  EXPECT_TRUE(check_simplification(r, 14).poor);   // over a quarter of the faces
  r.base_faces_asked = 3000;
  EXPECT_FALSE(check_simplification(r, 14).poor);  // as asked
  // Small bases never warn: 100 of 100 faces.
  r.clean.output_faces = 100;
  r.base_faces = 100;
  r.base_faces_asked = 25;
  EXPECT_FALSE(check_simplification(r, 14).poor);
}

TEST(CheckSimplificationTest, NamesACauseOnlyWhenTheCountsShowIt) {
  PrecomputeReport r;
  r.clean.output_faces = 6000;
  r.base_faces_asked = 128;
  r.base_faces = 2000;
  r.build.components = 500;
  r.build.closed_components = 500;
  r.build.closed_at_minimum = 100;  // 400 faces: under a quarter of 2000
  SimplificationCheck c = check_simplification(r, 14);
  ASSERT_TRUE(c.poor);
  EXPECT_EQ(c.causes, std::vector<std::string>{"components"});  // 500 closed: at least 2000
  r.build.components = r.build.closed_components = 100;
  c = check_simplification(r, 14);
  EXPECT_TRUE(c.causes.empty()) << c.summary;
  EXPECT_NE(c.summary.find("no single cause"), std::string::npos) << c.summary;
  r.build.zero_area_faces = 7;  // slivers, but no degenerate refusals: not named
  r.build.rejected_foldover = r.build.rejected_geometry = 50;
  c = check_simplification(r, 14);
  EXPECT_TRUE(c.causes.empty()) << c.summary;
  EXPECT_NE(c.refused.find("50 would flip a triangle"), std::string::npos) << c.refused;
  r.build.rejected_degenerate = 60;
  r.build.rejected_geometry = 110;
  c = check_simplification(r, 14);
  EXPECT_EQ(c.causes, std::vector<std::string>{"zero_area_faces"});
  EXPECT_NE(c.summary.find("7 input faces have zero area"), std::string::npos) << c.summary;
  // Faces flattened by the grid: finer grids give them back their area.
  EXPECT_NE(c.hint.find("more --bits (now 14, up to 24) gives thin parts"), std::string::npos)
      << c.hint;
  EXPECT_EQ(check_simplification(r, 24).hint.find("--bits"), std::string::npos);
  r.build.small_components = 90;
  r.build.small_component_faces = 1500;
  c = check_simplification(r, 24);
  EXPECT_EQ(c.causes, (std::vector<std::string>{"small_components", "zero_area_faces"}));
  EXPECT_EQ(c.hint.find("--bits"), std::string::npos) << c.hint;  // already at the most bits
  c = check_simplification(r, 14);
  EXPECT_NE(c.hint.find("gives small and thin parts room"), std::string::npos) << c.hint;
  EXPECT_EQ(c.hint.find("--bits"), c.hint.rfind("--bits")) << c.hint;  // one hint for both
}

}  // namespace
}  // namespace pm::test
