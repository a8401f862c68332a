#include "server/precompute/build_args.h"

#include <gtest/gtest.h>

namespace pm {
namespace {

TEST(BuildArgsTest, DefaultsMatchTheDocs) {
  Result<BuildArgs> a = parse_build_args({"in.ply", "-o", "out.pm"});
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_EQ(a->precompute.input, "in.ply");
  EXPECT_EQ(a->precompute.output, "out.pm");
  EXPECT_EQ(a->precompute.bits, 14);
  EXPECT_TRUE(a->precompute.auto_base_faces);
  EXPECT_EQ(a->precompute.build.metric, QuadricMetric::kArea);
  EXPECT_EQ(a->precompute.build.mode, CollapseMode::kFull);
  EXPECT_FALSE(a->json);
  EXPECT_FALSE(a->quiet);
}

TEST(BuildArgsTest, ParsesEveryOptionInBothForms) {
  Result<BuildArgs> a =
      parse_build_args({"--output=out.pm", "--bits=24", "--base-faces", "50", "--metric", "average",
                        "--mode=half", "--json", "--quiet", "in.obj"});
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_EQ(a->precompute.output, "out.pm");
  EXPECT_EQ(a->precompute.bits, 24);
  EXPECT_FALSE(a->precompute.auto_base_faces);
  EXPECT_EQ(a->precompute.build.base_faces, 50u);
  EXPECT_EQ(a->precompute.build.metric, QuadricMetric::kAreaAverage);
  EXPECT_EQ(a->precompute.build.mode, CollapseMode::kHalfEdge);
  EXPECT_TRUE(a->json);
  EXPECT_TRUE(a->quiet);
  EXPECT_EQ(a->precompute.encode.format_minor, kPmVersionMinor);  // the newest by default
  Result<BuildArgs> f = parse_build_args({"in.obj", "-o", "o.pm", "--format=1.3"});
  ASSERT_TRUE(f) << f.status().message();
  EXPECT_EQ(f->precompute.encode.format_minor, 3);
}

TEST(BuildArgsTest, BaseFacesTakesZeroOrAuto) {
  Result<BuildArgs> coarsest = parse_build_args({"in.ply", "-o", "out.pm", "--base-faces", "0"});
  ASSERT_TRUE(coarsest) << coarsest.status().message();
  EXPECT_FALSE(coarsest->precompute.auto_base_faces);
  EXPECT_EQ(coarsest->precompute.build.base_faces, 0u);
  Result<BuildArgs> automatic =
      parse_build_args({"in.ply", "-o", "out.pm", "--base-faces", "7", "--base-faces=auto"});
  ASSERT_TRUE(automatic) << automatic.status().message();
  EXPECT_TRUE(automatic->precompute.auto_base_faces);
  Result<BuildArgs> bad = parse_build_args({"in.ply", "-o", "out.pm", "--base-faces", "some"});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find("--base-faces"), std::string::npos);
}

TEST(BuildArgsTest, DefaultBaseFacesFollowTheMeshWithinBounds) {
  EXPECT_EQ(default_base_faces(69451), 347u);     // bunny: 1/200
  EXPECT_EQ(default_base_faces(12946), 128u);     // fandisk: the floor
  EXPECT_EQ(default_base_faces(1000000), 4096u);  // knot-1m: the cap
  EXPECT_EQ(default_base_faces(300), 75u);        // small meshes: at most a quarter
  EXPECT_EQ(default_base_faces(12), 3u);
  EXPECT_EQ(default_base_faces(0), 0u);
}

TEST(BuildArgsTest, FastTurnsOffTheQualityTermsOnly) {
  Result<BuildArgs> a = parse_build_args({"in.ply", "-o", "out.pm", "--metric", "average", "--fast"});
  ASSERT_TRUE(a) << a.status().message();
  const BuildOptions& b = a->precompute.build;
  EXPECT_FALSE(b.preserve_volume);
  EXPECT_EQ(b.memoryless_weight, 0.0);
  EXPECT_FALSE(b.snap_search);
  EXPECT_EQ(b.metric, QuadricMetric::kAreaAverage);  // kept
  Result<BuildArgs> d = parse_build_args({"in.ply", "-o", "out.pm"});
  ASSERT_TRUE(d);
  EXPECT_TRUE(d->precompute.build.preserve_volume);
  EXPECT_GT(d->precompute.build.memoryless_weight, 0.0);
  EXPECT_TRUE(d->precompute.build.snap_search);
  EXPECT_FALSE(parse_build_args({"in.ply", "-o", "out.pm", "--fast=1"}));
}

TEST(BuildArgsTest, LatticeTurnsOnLatticePlacementAtTheGivenShift) {
  Result<BuildArgs> d = parse_build_args({"in.ply", "-o", "out.pm"});
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->precompute.build.lattice_placement);  // off by default
  for (int shift = 4; shift <= 6; ++shift) {
    Result<BuildArgs> a = parse_build_args({"in.ply", "-o", "out.pm", "--lattice", std::to_string(shift)});
    ASSERT_TRUE(a) << a.status().message();
    EXPECT_TRUE(a->precompute.build.lattice_placement);
    EXPECT_EQ(a->precompute.build.lattice_shift, shift);
  }
  for (const char* bad : {"3", "7", "on", ""}) {
    EXPECT_FALSE(parse_build_args({"in.ply", "-o", "out.pm", "--lattice", bad})) << bad;
  }
}

TEST(BuildArgsTest, HelpWinsOverEverythingElse) {
  Result<BuildArgs> a = parse_build_args({"--bits", "99", "--help"});
  // --bits 99 is rejected before --help is seen; --help first is always fine.
  EXPECT_FALSE(a);
  Result<BuildArgs> b = parse_build_args({"--help", "--bits", "99"});
  ASSERT_TRUE(b);
  EXPECT_TRUE(b->help);
}

TEST(BuildArgsTest, RejectsBadValuesWithAMessage) {
  const std::vector<std::vector<std::string>> cases = {
      {"in.ply", "-o", "o.pm", "--bits", "30"},
      {"in.ply", "-o", "o.pm", "--bits", "+9"},
      {"in.ply", "-o", "o.pm", "--bits", ""},
      {"in.ply", "-o", "o.pm", "--metric", "x"},
      {"in.ply", "-o", "o.pm", "--mode"},
      {"in.ply", "-o", "o.pm", "--json=1"},
      {"in.ply", "-o", "o.pm", "--format", "1.6"},
      {"in.ply", "-o", "o.pm", "--format", "2.0"},
      {"in.ply", "-o", "o.pm", "--format", "1"},
      {"in.ply"},
      {"in.ply", "-o", "in.ply"},
  };
  for (const auto& args : cases) {
    Result<BuildArgs> a = parse_build_args(args);
    EXPECT_FALSE(a) << ::testing::PrintToString(args);
    if (!a) {
      EXPECT_EQ(a.status().code(), StatusCode::kInvalidArgument);
      EXPECT_FALSE(a.status().message().empty());
    }
  }
}

}  // namespace
}  // namespace pm
