// End-to-end tests of pmstream-build and pmstream-client: they run the real executables (paths
// from CMake: PM_BUILD_EXE, PM_CLIENT_EXE) on the bundled sample and on small broken inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/mesh_io.h"
#include "proto/pm_file.h"
#include "proto/pm_transcode.h"
#include "server/precompute/precompute.h"
#include "test_meshes.h"
#include "tools/tool_runner.h"

namespace pm::test {
namespace {

using nlohmann::json;

const std::string kBuild = PM_BUILD_EXE;
const std::string kClient = PM_CLIENT_EXE;

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name();
}

size_t line_count(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

// A failure the tool reported itself: the expected exit code, a message that names `file`, and
// no sanitizer report (ASan also exits with 1, so the code alone would not tell).
void expect_clean_failure(const RunResult& r, int code, const std::string& file) {
  EXPECT_EQ(r.exit_code, code) << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos)
      << "message does not name " << file << ": " << r.err;
  EXPECT_EQ(r.err.find("Sanitizer"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("runtime error"), std::string::npos) << r.err;
}

// A usage error: exit 2, and a hint to --help.
void expect_usage_error(const RunResult& r) {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--help"), std::string::npos) << r.err;
}

json parse_json(const std::string& text) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << "not one JSON object: " << text;
  return j;
}

class ToolsTest : public ::testing::Test {
 protected:
  ToolsTest() : dir_(test_name()) {}

  RunResult build(std::vector<std::string> args) { return run_tool(kBuild, args, dir_); }
  RunResult client(std::vector<std::string> args) { return run_tool(kClient, args, dir_); }

  // Builds the bundled sample into `pm_path()` and returns the --json report.
  json build_sample(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {sample_path(), "-o", pm_path(), "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    const RunResult r = build(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return parse_json(r.out);
  }
  json info_json(const std::string& pm) {
    const RunResult r = client({"info", pm, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return parse_json(r.out);
  }
  std::string pm_path() const { return dir_.file("bunny.pm"); }
  std::string file(const std::string& name) const { return dir_.file(name); }

  ScratchDir dir_;
};

// --- pmstream-build -------------------------------------------------------------------------

TEST_F(ToolsTest, BuildPrintsSummaryAndWritesFile) {
  const RunResult r = build({sample_path(), "-o", pm_path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* word : {"input", "cleaned", "base mesh", "vsplits", "bytes per vsplit",
                           "seconds", "peak memory", "model units"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing from:\n" << r.out;
  }
  // stderr is a file here, not a terminal: no progress bar.
  EXPECT_EQ(r.err, "");
  EXPECT_GT(std::filesystem::file_size(pm_path()), 100u);
  EXPECT_FALSE(std::filesystem::exists(pm_path() + ".tmp"));
  EXPECT_EQ(r.out.find("ignored"), std::string::npos) << "the sample has positions and faces only";
}

// A textured model streams as its shape: the summary and the JSON say what was left out.
TEST_F(ToolsTest, BuildNamesWhatTheInputHadBesidesPositionsAndFaces) {
  const std::string obj = file("textured.obj");
  write_text(obj, "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\nusemtl m\n"
                  "f 1/1/1 3/1/1 2/1/1\nf 1/1/1 2/1/1 4/1/1\nf 1/1/1 4/1/1 3/1/1\nf 2/1/1 3/1/1 4/1/1\n");
  const RunResult r = build({obj, "-o", file("textured.pm")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ignored     materials, normals, texture coordinates (only positions and faces are kept)"),
            std::string::npos)
      << r.out;
  const RunResult j = build({obj, "-o", file("textured.pm"), "--json"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_EQ(parse_json(j.out)["ignored"], json({"materials", "normals", "texture coordinates"}));
}

TEST_F(ToolsTest, BuildJsonHasRequiredKeysAndConsistentCounts) {
  const json j = build_sample();
  for (const char* key :
       {"input_vertices", "input_faces", "cleaned_vertices", "cleaned_faces", "base_vertices",
        "base_faces", "vsplits", "bytes", "seconds", "peak_memory_bytes", "clean", "options",
        "rejected_link", "rejected_geometry", "base_error", "base_error_model", "stage_seconds",
        "finest_checksum"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  for (const char* key : {"welded_vertices", "unreferenced_vertices", "degenerate_faces",
                          "duplicate_faces", "flipped_faces", "cut_edges", "split_vertices"}) {
    EXPECT_TRUE(j["clean"].contains(key)) << key;
  }
  Result<Mesh> input = read_mesh(sample_path());
  ASSERT_TRUE(input) << input.status().message();
  EXPECT_EQ(j["input_vertices"], input->vertex_count());
  EXPECT_EQ(j["input_faces"], input->face_count());
  EXPECT_EQ(j["ignored"], json::array());
  EXPECT_EQ(j["base_vertices"].get<uint64_t>() + j["vsplits"].get<uint64_t>(),
            j["cleaned_vertices"].get<uint64_t>());
  EXPECT_EQ(j["full_faces"], j["cleaned_faces"]);
  EXPECT_EQ(j["bytes"], std::filesystem::file_size(pm_path()));
  EXPECT_GT(j["peak_memory_bytes"].get<uint64_t>(), 0u);
  EXPECT_EQ(j["options"]["bits"], 14);
  EXPECT_EQ(j["options"]["metric"], "area");
  EXPECT_EQ(j["options"]["mode"], "full");
}

TEST_F(ToolsTest, BuildHonoursOptions) {
  const json j = build_sample({"--bits", "10", "--metric=average", "--mode", "half", "--base-faces",
                               "200", "--base-encoding", "raw"});
  EXPECT_EQ(j["options"]["bits"], 10);
  EXPECT_EQ(j["options"]["metric"], "average");
  EXPECT_EQ(j["options"]["mode"], "half");
  EXPECT_EQ(j["options"]["base_faces"], 200);
  EXPECT_EQ(j["options"]["base_encoding"], "raw");
  EXPECT_LE(j["base_faces"].get<int>(), 200);
  EXPECT_GT(j["base_faces"].get<int>(), 100);  // it stops near the target, not at the bottom
  const json info = info_json(pm_path());
  EXPECT_EQ(info["header"]["bits"], 10);
  EXPECT_EQ(info["base_encoding"], "raw");
  EXPECT_EQ(info["bytes"]["base"], j["base_chunk_bytes"]);
}

TEST_F(ToolsTest, BuildFormatWritesOnlyThatVersionsEncodingsForTheSameMesh) {
  const std::string newest = file("newest.pm");
  ASSERT_EQ(build({sample_path(), "-o", newest, "--quiet"}).exit_code, 0);
  const json j = build_sample({"--format", "1.2"});
  EXPECT_EQ(j["options"]["format"], "1.2");
  Result<std::vector<uint8_t>> bytes = read_file(pm_path());
  ASSERT_TRUE(bytes.is_ok());
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(bytes->data(), bytes->size(), &info).is_ok());
  EXPECT_EQ(info.header.version_minor, 2);
  EXPECT_EQ(minor_needed(bytes->data(), info.chunks), 2);  // coded, in encoding 2
  // The same meshes as the newest format's, and its checksum.
  const std::string a = file("a.ply"), b = file("b.ply");
  const RunResult d = client({"decode", pm_path(), "-o", a});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_NE(d.out.find("checksum ok"), std::string::npos) << d.out;
  ASSERT_EQ(client({"decode", newest, "-o", b}).exit_code, 0);
  EXPECT_EQ(read_file(a).value(), read_file(b).value());
  expect_usage_error(build({sample_path(), "-o", pm_path(), "--format", "1.9"}));
  expect_usage_error(build({sample_path(), "-o", pm_path(), "--format=2.0"}));
}

TEST_F(ToolsTest, BuildPicksTheBaseSizeUnlessTold) {
  const json automatic = build_sample();
  const uint32_t target = default_base_faces(automatic["cleaned_faces"].get<uint32_t>());
  EXPECT_EQ(automatic["options"]["base_faces"], target);
  EXPECT_EQ(automatic["options"]["base_faces_auto"], true);
  EXPECT_LE(automatic["base_faces"].get<uint32_t>(), target);
  EXPECT_GT(automatic["base_faces"].get<uint32_t>(), target / 2);
  const json coarsest = build_sample({"--base-faces", "0"});
  EXPECT_EQ(coarsest["options"]["base_faces_auto"], false);
  EXPECT_LT(coarsest["base_faces"].get<uint32_t>(), target / 2);
  EXPECT_GT(coarsest["vsplits"].get<uint32_t>(), automatic["vsplits"].get<uint32_t>());
}

TEST_F(ToolsTest, BuildStoresTheBaseWithDracoByDefault) {
  const json j = build_sample({"--base-faces", "500"});
  EXPECT_EQ(j["base_encoding"], "draco");
  const json info = info_json(pm_path());
  EXPECT_EQ(info["base_encoding"], "draco");
  EXPECT_EQ(info["bytes"]["base"], j["base_chunk_bytes"]);
  // Much smaller than raw (12 bytes per vertex and per face).
  EXPECT_LT(j["base_chunk_bytes"].get<uint64_t>(),
            12 * (j["base_vertices"].get<uint64_t>() + j["base_faces"].get<uint64_t>()) / 2);
  // The renumbered PM still decodes to the checksummed full mesh.
  const RunResult r = client({"decode", pm_path(), "-o", file("full.ply")});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("checksum ok"), std::string::npos) << r.out;
}

TEST_F(ToolsTest, BuildQuietPrintsNothing) {
  const RunResult r = build({sample_path(), "-o", pm_path(), "--quiet"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
}

TEST_F(ToolsTest, BuildHelpExitsZero) {
  const RunResult r = build({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("Usage: pmstream-build"), std::string::npos);
  EXPECT_NE(r.out.find("--bits"), std::string::npos);
}

TEST_F(ToolsTest, BuildRejectsBadOptionsAsUsageErrors) {
  const std::string in = sample_path(), out = pm_path();
  const std::vector<std::vector<std::string>> cases = {
      {in, "-o", out, "--bits", "30"},
      {in, "-o", out, "--bits", "7"},
      {in, "-o", out, "--bits", "12x"},
      {in, "-o", out, "--metric", "volume"},
      {in, "-o", out, "--mode", "quarter"},
      {in, "-o", out, "--base-faces", "-1"},
      {in, "-o", out, "--base-encoding", "zstd"},
      {in},
      {"-o", out},
      {in, "-o"},
      {in, "-o", out, "--frobnicate"},
      {in, in, "-o", out},
      {},
  };
  for (const auto& args : cases) {
    SCOPED_TRACE(::testing::PrintToString(args));
    const RunResult r = build(args);
    expect_usage_error(r);
    EXPECT_FALSE(std::filesystem::exists(out));
  }
  const RunResult bits = build({in, "-o", out, "--bits", "30"});
  EXPECT_NE(bits.err.find("8..24"), std::string::npos) << bits.err;
  const RunResult missing_o = build({in});
  EXPECT_NE(missing_o.err.find("-o"), std::string::npos) << missing_o.err;
}

constexpr const char* kPlyHeader3v1f =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST_F(ToolsTest, BuildReportsInputErrorsNamingTheFile) {
  struct Case {
    const char* name;
    std::string contents;  // empty: do not create the file
  };
  std::vector<uint8_t> sample = read_bytes(sample_path());
  const std::string truncated(sample.begin(), sample.begin() + sample.size() / 2);
  const std::vector<Case> cases = {
      {"missing.ply", ""},
      {"nan.ply", std::string(kPlyHeader3v1f) + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"},
      {"bad-index.ply", std::string(kPlyHeader3v1f) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"},
      {"truncated.ply", truncated},
      {"empty.ply",
       "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
       "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"},
      {"mesh.xyz", "0 0 0\n"},
      {"garbage.stl", "this is not an STL file at all"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = file(c.name);
    if (!c.contents.empty()) write_text(path, c.contents);
    const RunResult r = build({path, "-o", pm_path()});
    expect_clean_failure(r, 1, c.name);
    EXPECT_EQ(line_count(r.err), 1u) << "not one line: " << r.err;
    EXPECT_EQ(r.err.rfind("pmstream-build: ", 0), 0u) << r.err;
    EXPECT_FALSE(std::filesystem::exists(pm_path()));
  }
}

TEST_F(ToolsTest, BuildReportsUnwritableOutput) {
  const std::string out = file("no-such-dir/out.pm");
  const RunResult r = build({sample_path(), "-o", out});
  expect_clean_failure(r, 1, "no-such-dir/out.pm");
}

// --- pmstream-client info -------------------------------------------------------------------

TEST_F(ToolsTest, InfoJsonMatchesTheBuild) {
  const json b = build_sample();
  const json j = info_json(pm_path());
  EXPECT_TRUE(j["complete"].get<bool>());
  EXPECT_EQ(j["file_bytes"], b["bytes"]);
  EXPECT_EQ(j["bytes"]["total"], b["bytes"]);
  const json& h = j["header"];
  EXPECT_EQ(h["version_major"], 1);
  EXPECT_EQ(h["bits"], 14);
  EXPECT_EQ(h["base_vertices"], b["base_vertices"]);
  EXPECT_EQ(h["base_faces"], b["base_faces"]);
  EXPECT_EQ(h["vsplit_count"], b["vsplits"]);
  EXPECT_EQ(h["full_vertices"], b["cleaned_vertices"]);
  EXPECT_EQ(h["full_faces"], b["cleaned_faces"]);
  EXPECT_EQ(h["finest_checksum"], b["finest_checksum"]);
  // The parts add up to the file.
  const json& by = j["bytes"];
  EXPECT_EQ(by["signature"].get<uint64_t>() + by["header"].get<uint64_t>() +
                by["base"].get<uint64_t>() + by["vsplits"].get<uint64_t>() +
                by["done"].get<uint64_t>() + by["other"].get<uint64_t>(),
            by["total"].get<uint64_t>());
  EXPECT_GT(j["bits_per_vertex"].get<double>(), 0);
  // The LOD table: the base, then one row per batch; sizes grow, errors shrink.
  const json& lods = j["lods"];
  ASSERT_EQ(lods.size(), h["batch_count"].get<size_t>() + 1);
  EXPECT_EQ(lods[0]["vsplits"], 0);
  EXPECT_EQ(lods[0]["faces"], h["base_faces"]);
  for (size_t k = 1; k < lods.size(); ++k) {
    EXPECT_GT(lods[k]["vsplits"], lods[k - 1]["vsplits"]);
    EXPECT_GT(lods[k]["faces"], lods[k - 1]["faces"]);
    EXPECT_GT(lods[k]["bytes"], lods[k - 1]["bytes"]);
    EXPECT_LE(lods[k]["error_model"], lods[k - 1]["error_model"]);
  }
  EXPECT_EQ(lods.back()["faces"], h["full_faces"]);
  EXPECT_EQ(lods.back()["vsplits"], h["vsplit_count"]);
  EXPECT_LE(lods.back()["bytes"].get<uint64_t>(), by["total"].get<uint64_t>());
}

TEST_F(ToolsTest, InfoPrintsHeaderAndTable) {
  build_sample();
  const RunResult r = client({"info", pm_path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* word : {"version 1.", "14 bits", "bbox", "checksum 0x", "HEAD", "BASE", "VSPL",
                           "bits/vertex", "error(model)", "base"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing from:\n" << r.out;
  }
}

// --- pmstream-client decode -----------------------------------------------------------------

TEST_F(ToolsTest, DecodeFacesGivesTheFinestLodWithinTheLimit) {
  build_sample();
  const std::string out = file("lod500.ply");
  const RunResult r = client({"decode", pm_path(), "--faces", "500", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Result<Mesh> m = read_mesh(out);
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_LE(m->face_count(), 500u);
  EXPECT_GE(m->face_count(), 498u);  // one more split would pass 500 (a split adds <= 2 faces)
}

TEST_F(ToolsTest, DecodeWithoutOptionsGivesTheCleanedFullMesh) {
  const json b = build_sample();
  for (const char* name : {"full.ply", "full.obj"}) {
    SCOPED_TRACE(name);
    const std::string out = file(name);
    const RunResult r = client({"decode", pm_path(), "-o", out});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("checksum ok"), std::string::npos) << r.out;
    Result<Mesh> m = read_mesh(out);
    ASSERT_TRUE(m) << m.status().message();
    EXPECT_EQ(m->face_count(), b["cleaned_faces"].get<uint32_t>());
    EXPECT_EQ(m->vertex_count(), b["cleaned_vertices"].get<uint32_t>());
  }
  // Positions come back in model units: within a grid step of the input's bounding box.
  Result<Mesh> in = read_mesh(sample_path());
  Result<Mesh> out = read_mesh(file("full.ply"));
  ASSERT_TRUE(in && out);
  const double step = info_json(pm_path())["header"]["step"].get<double>();
  for (int k = 0; k < 3; ++k) {
    float in_min = 1e30f, out_min = 1e30f;
    for (size_t i = k; i < in->positions.size(); i += 3)
      in_min = std::min(in_min, in->positions[i]);
    for (size_t i = k; i < out->positions.size(); i += 3)
      out_min = std::min(out_min, out->positions[i]);
    EXPECT_NEAR(in_min, out_min, step) << "axis " << k;
  }
}

TEST_F(ToolsTest, DecodeVerticesAndErrorTargets) {
  build_sample();
  const json info = info_json(pm_path());
  const RunResult v = client({"decode", pm_path(), "--vertices", "100", "-o", file("v.ply")});
  ASSERT_EQ(v.exit_code, 0) << v.err;
  Result<Mesh> mv = read_mesh(file("v.ply"));
  ASSERT_TRUE(mv);
  EXPECT_EQ(mv->vertex_count(), 100u);

  // The error of the LOD after batch 2 is met by that LOD, and by no coarser one (errors are
  // per split, so the coarsest LOD meeting it may come a little before the batch end).
  const json& row = info["lods"][2];
  const std::string e = std::to_string(row["error_model"].get<double>() * 1.0001);
  const RunResult r = client({"decode", pm_path(), "--error", e, "-o", file("e.ply")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Result<Mesh> me = read_mesh(file("e.ply"));
  ASSERT_TRUE(me);
  EXPECT_LE(me->vertex_count(), row["vertices"].get<uint32_t>());
  EXPECT_GT(me->vertex_count(), info["lods"][1]["vertices"].get<uint32_t>());

  // Error 0 needs every split.
  const RunResult zero = client({"decode", pm_path(), "--error", "0", "-o", file("z.ply")});
  ASSERT_EQ(zero.exit_code, 0) << zero.err;
  EXPECT_EQ(read_mesh(file("z.ply"))->face_count(), info["header"]["full_faces"].get<uint32_t>());
}

TEST_F(ToolsTest, DecodeBelowTheBaseMeshWarnsAndWritesTheBase) {
  build_sample();
  const RunResult r = client({"decode", pm_path(), "--faces", "1", "-o", file("b.ply")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos);
  EXPECT_EQ(read_mesh(file("b.ply"))->face_count(),
            info_json(pm_path())["header"]["base_faces"].get<uint32_t>());
}

TEST_F(ToolsTest, DecodeRejectsBadCommandLines) {
  build_sample();
  const std::string pm = pm_path(), out = file("o.ply");
  const std::vector<std::vector<std::string>> cases = {
      {"decode", pm},
      {"decode", "-o", out},
      {"decode", pm, "-o", file("o.stl")},
      {"decode", pm, "--faces", "10", "--vertices", "10", "-o", out},
      {"decode", pm, "--faces", "many", "-o", out},
      {"decode", pm, "--error", "-1", "-o", out},
      {"decode", pm, "--error", "nan", "-o", out},
      {"decode", pm, "--bogus", "-o", out},
      {"info", pm, "--bogus"},
      {"info"},
  };
  for (const auto& args : cases) {
    SCOPED_TRACE(::testing::PrintToString(args));
    expect_usage_error(client(args));
    EXPECT_FALSE(std::filesystem::exists(out));
  }
  EXPECT_EQ(client({}).exit_code, 2);
  EXPECT_EQ(client({"frobnicate"}).exit_code, 2);
  EXPECT_EQ(client({"--help"}).exit_code, 0);
  EXPECT_EQ(client({"decode", "--help"}).exit_code, 0);
  EXPECT_EQ(client({"info", "--help"}).exit_code, 0);
}

TEST_F(ToolsTest, DecodeAndInfoRejectAMissingFile) {
  for (const char* cmd : {"decode", "info"}) {
    std::vector<std::string> args = {cmd, file("absent.pm")};
    if (std::string(cmd) == "decode") args.insert(args.end(), {"-o", file("o.ply")});
    expect_clean_failure(client(args), 1, "absent.pm");
  }
}

TEST_F(ToolsTest, DecodeAndInfoRejectATruncatedFile) {
  build_sample();
  const std::vector<uint8_t> bytes = read_bytes(pm_path());
  const std::string cut = file("cut.pm");
  write_bytes(cut, bytes.data(), bytes.size() - 20);  // inside the last VSPL chunk
  expect_clean_failure(client({"decode", cut, "-o", file("o.ply")}), 1, "cut.pm");
  const RunResult info = client({"info", cut});
  expect_clean_failure(info, 1, "cut.pm");
  EXPECT_NE(info.err.find("truncated"), std::string::npos) << info.err;
  EXPECT_FALSE(std::filesystem::exists(file("o.ply")));
}

TEST_F(ToolsTest, DecodeOfAPrefixOnABatchBoundaryDecodesWhatIsThere) {
  build_sample();
  const json info = info_json(pm_path());
  const json& row = info["lods"][2];
  const std::vector<uint8_t> bytes = read_bytes(pm_path());
  const std::string part = file("part.pm");
  write_bytes(part, bytes.data(), row["bytes"].get<size_t>());

  const RunResult r = client({"decode", part, "-o", file("p.ply")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("partial"), std::string::npos) << r.err;
  EXPECT_EQ(read_mesh(file("p.ply"))->face_count(), row["faces"].get<uint32_t>());

  const json pj = info_json(part);
  EXPECT_FALSE(pj["complete"].get<bool>());
  EXPECT_EQ(pj["received"]["vsplits"], row["vsplits"]);
  EXPECT_EQ(pj["lods"].size(), 3u);
}

TEST_F(ToolsTest, SampledPrefixesEitherFailCleanlyOrEndOnAChunk) {
  build_sample();
  const json info = info_json(pm_path());
  std::vector<size_t> boundaries;  // prefixes that are valid partial streams
  for (const json& row : info["lods"]) boundaries.push_back(row["bytes"].get<size_t>());
  const std::vector<uint8_t> bytes = read_bytes(pm_path());
  const std::string part = file("prefix.pm");
  // Every byte of the first chunks (signature, HEAD, BASE) would take too many processes:
  // sample them, plus each boundary and its neighbours.
  std::vector<size_t> sizes = {0, 1, 7, 8, 9, 16, 50, 99, 100, 101};
  for (size_t b : boundaries) sizes.insert(sizes.end(), {b - 1, b, b + 1});
  for (size_t n = 0; n < bytes.size(); n += bytes.size() / 16 + 1) sizes.push_back(n);
  for (size_t n : sizes) {
    if (n >= bytes.size()) continue;
    SCOPED_TRACE("prefix " + std::to_string(n));
    write_bytes(part, bytes.data(), n);
    const RunResult r = client({"info", part, "--json"});
    if (std::find(boundaries.begin(), boundaries.end(), n) != boundaries.end()) {
      EXPECT_EQ(r.exit_code, 0) << r.err;
    } else {
      expect_clean_failure(r, 1, "prefix.pm");
    }
  }
}

TEST_F(ToolsTest, DecodeAndInfoRejectAFlippedByte) {
  build_sample();
  const std::vector<uint8_t> bytes = read_bytes(pm_path());
  // One flip in the HEAD payload, one in the base mesh, one late in the vsplits.
  for (size_t at : {size_t(20), size_t(120), bytes.size() - 100}) {
    SCOPED_TRACE("byte " + std::to_string(at));
    std::vector<uint8_t> bad = bytes;
    bad[at] ^= 0x04;
    const std::string path = file("flipped.pm");
    write_bytes(path, bad.data(), bad.size());
    expect_clean_failure(client({"decode", path, "-o", file("o.ply")}), 1, "flipped.pm");
    expect_clean_failure(client({"info", path}), 1, "flipped.pm");
    EXPECT_FALSE(std::filesystem::exists(file("o.ply")));
  }
}

TEST_F(ToolsTest, DecodeOfACoarseLodReadsOnlyTheBatchesItNeeds) {
  // Damage after the LOD asked for is not read: a streamed prefix would give the same LOD.
  build_sample();
  const std::vector<uint8_t> bytes = read_bytes(pm_path());
  // The damage lies past the first two 4096-byte slices read_pm_file decodes, which hold
  // every LOD asked for below.
  ASSERT_GT(bytes.size(), 2 * 4096u + 100);
  std::vector<uint8_t> bad = bytes;
  bad[bytes.size() - 100] ^= 0x04;
  const std::string path = file("late-flip.pm");
  write_bytes(path, bad.data(), bad.size());
  for (const std::vector<std::string>& target :
       {std::vector<std::string>{"--faces", "500"}, {"--vertices", "100"}, {"--error", "0.05"}}) {
    SCOPED_TRACE(target[0]);
    std::vector<std::string> good_args = {"decode", pm_path(), "-o", file("good.ply")};
    std::vector<std::string> bad_args = {"decode", path, "-o", file("bad.ply")};
    good_args.insert(good_args.end(), target.begin(), target.end());
    bad_args.insert(bad_args.end(), target.begin(), target.end());
    const RunResult good = client(good_args), late = client(bad_args);
    ASSERT_EQ(good.exit_code, 0) << good.err;
    ASSERT_EQ(late.exit_code, 0) << late.err;
    EXPECT_EQ(late.err, "");  // no partial-stream warning: it stopped by choice
    EXPECT_EQ(read_bytes(file("good.ply")), read_bytes(file("bad.ply")));
  }
  // The whole mesh needs every byte, so the flip is found.
  expect_clean_failure(client({"decode", path, "-o", file("o.ply")}), 1, "late-flip.pm");
}

TEST_F(ToolsTest, DecodeDetectsAFinestChecksumMismatch) {
  // A well-framed file (every CRC right) whose header checksum is wrong: only rebuilding the
  // finest LOD can tell.
  build_sample();
  const std::vector<uint8_t> bytes = read_bytes(pm_path());
  DecodeInfo di;
  Result<ProgressiveMesh> pm = decode_pm(bytes.data(), bytes.size(), &di);
  ASSERT_TRUE(pm) << pm.status().message();
  const std::vector<uint8_t> wrong = encode_pm(*pm, di.header.finest_checksum ^ 1u);
  const std::string path = file("wrong-checksum.pm");
  write_bytes(path, wrong.data(), wrong.size());

  const RunResult full = client({"decode", path, "-o", file("o.ply")});
  expect_clean_failure(full, 1, "wrong-checksum.pm");
  EXPECT_NE(full.err.find("checksum"), std::string::npos) << full.err;
  EXPECT_FALSE(std::filesystem::exists(file("o.ply")));
  // A coarser LOD has no checksum to check.
  EXPECT_EQ(client({"decode", path, "--faces", "100", "-o", file("c.ply")}).exit_code, 0);
}

}  // namespace
}  // namespace pm::test
