// The models every server test streams, built once per test executable: a small cube with
// small batches (many frames), a sphere, and the bundled bunny sample through the real
// precompute pipeline.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/checksum.h"
#include "server/precompute/precompute.h"
#include "server_test_util.h"
#include "test_meshes.h"

namespace pm::test {

struct TestModel {
  std::vector<uint8_t> bytes;
  PmHeader header;
  std::vector<ChunkSpan> chunks;  // of the file
  // Byte offset where VSPL batch k starts (k = batch_count: where DONE starts).
  uint64_t batch_offset(uint32_t k) const {
    uint32_t seen = 0;
    for (const ChunkSpan& c : chunks) {
      if (c.type == kChunkDone && seen == k) return c.offset;
      if (c.type == kChunkVspl && seen++ == k) return c.offset;
    }
    return bytes.size();
  }
  // The most bytes one stream unit spans (signature + HEAD + BASE, a batch, or DONE): what one
  // write in flight holds at most when every frame carries one unit.
  uint64_t largest_unit() const {
    uint64_t largest = 0;
    for (uint32_t k = 0; k <= header.batch_count; ++k) {
      const uint64_t begin = k == 0 ? 0 : batch_offset(k - 1);
      largest = std::max(largest, batch_offset(k) - begin);
    }
    return std::max<uint64_t>(largest, bytes.size() - batch_offset(header.batch_count));
  }
};

// Decodes a stream and checks the finest checksum when it is complete; "" when all is well.
inline std::string check_stream(const std::vector<uint8_t>& bytes, bool expect_complete) {
  DecodeInfo info;
  Result<ProgressiveMesh> pm = decode_pm(bytes.data(), bytes.size(), &info);
  if (!pm) return "decode: " + pm.status().message();
  if (info.complete != expect_complete) return "complete is " + std::to_string(info.complete);
  if (!expect_complete) return "";
  Result<uint32_t> sum = finest_lod_checksum(*pm);
  if (!sum) return "apply: " + sum.status().message();
  if (*sum != info.header.finest_checksum) return "finest checksum differs";
  return "";
}

class ServerModels {
 public:
  static ServerModels& get() {
    static ServerModels models;  // built once; the folder goes at exit
    return models;
  }
  const TestModel& operator[](const std::string& id) const { return models_.at(id); }
  std::string dir() const { return dir_->str(); }
  size_t size() const { return models_.size(); }

 private:
  ServerModels() : dir_(std::make_unique<TempDir>("models")) {
    EncodeOptions small;
    small.first_batch = 8;
    small.growth = 2;
    small.max_batch = 32;
    add("cube", make_pm_bytes(subdivided_cube(8), small));
    add("sphere", make_pm_bytes(uv_sphere(48, 64)));
    PrecomputeOptions p;
    p.input = sample_path();
    p.output = (dir_->path() / "bunny.pm").string();
    p.build = fast_build_options();
    const Status st = run_precompute(p, nullptr);
    EXPECT_TRUE(st) << st.message();
    Result<std::vector<uint8_t>> bunny = read_file(p.output);
    add("bunny", bunny ? *bunny : std::vector<uint8_t>());
  }

  void add(const std::string& id, std::vector<uint8_t> bytes) {
    EXPECT_FALSE(bytes.empty()) << id;
    TestModel m;
    DecodeInfo info;
    Result<ProgressiveMesh> pm = decode_pm(bytes.data(), bytes.size(), &info);
    EXPECT_TRUE(pm) << id << ": " << pm.status().message();
    m.header = info.header;
    m.chunks = info.chunks;
    m.bytes = std::move(bytes);
    write_file(dir_->path() / (id + ".pm"), m.bytes);
    models_[id] = std::move(m);
  }

  std::unique_ptr<TempDir> dir_;
  std::map<std::string, TestModel> models_;
};

// A stream that delivered the whole model: 101, the file's bytes, a clean decode, close 1000.
inline void expect_whole_model(const StreamResult& r, const TestModel& m, const std::string& id) {
  ASSERT_EQ(r.status, 101) << id;
  EXPECT_EQ(r.bytes, m.bytes) << id;
  EXPECT_EQ(check_stream(r.bytes, true), "") << id;
  EXPECT_EQ(r.close_code, 1000) << id;
}

// A test suite with one in-process server over ServerModels, started once for the suite. A
// suite that wants other options hides SetUpTestSuite() and calls start(its options).
class SuiteServerTest : public ::testing::Test {
 protected:
  static void start(const ServerOptions& options) { server_ = start_server(options).release(); }
  static void SetUpTestSuite() { start(test_options(ServerModels::get().dir())); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static uint16_t port() { return server_->port(); }
  static const TestModel& model(const std::string& id) { return ServerModels::get()[id]; }

  static inline Server* server_ = nullptr;
};

}  // namespace pm::test
