#include "server/net/model_store.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <future>
#include <map>
#include <mutex>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "alloc_hooks.h"
#include "server/net/model.h"
#include "server/net/stream_cursor.h"
#include "server_test_util.h"
#include "stream_tamper.h"
#include "test_meshes.h"

namespace pm {
namespace {

using test::make_pm_bytes;
using test::TempDir;

ModelStore::Options store_options(const std::string& dir) {
  ModelStore::Options o;
  o.models_dir = dir;
  return o;
}

class ModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    EncodeOptions small_batches;
    small_batches.first_batch = 16;
    small_batches.growth = 2;
    small_batches.max_batch = 64;
    bytes_ = new std::vector<uint8_t>(make_pm_bytes(test::subdivided_cube(6), small_batches));
  }
  static void TearDownTestSuite() { delete bytes_; }
  static std::vector<uint8_t>* bytes_;
};
std::vector<uint8_t>* ModelTest::bytes_ = nullptr;

TEST_F(ModelTest, IndexesUnitsAndBatches) {
  ASSERT_FALSE(bytes_->empty());
  Result<std::shared_ptr<const Model>> m = index_model("cube", "cube.pm", *bytes_);
  ASSERT_TRUE(m) << m.status().message();
  const Model& model = **m;
  const PmHeader& h = model.header;
  ASSERT_GE(h.batch_count, 3u);
  EXPECT_EQ(model.units(), h.batch_count + 3);
  EXPECT_EQ(model.unit_begin.front(), 0u);
  EXPECT_EQ(model.unit_begin.back(), bytes_->size());
  // Unit 0 is signature + HEAD (8 + 92), DONE is the last 12 bytes.
  EXPECT_EQ(model.unit_size(0), 100u);
  EXPECT_EQ(model.unit_size(model.done_unit()), 12u);
  uint64_t total = 0;
  for (uint32_t u = 0; u < model.units(); ++u) total += model.unit_size(u);
  EXPECT_EQ(total, bytes_->size());
  ASSERT_EQ(model.batches.size(), h.batch_count);
  EXPECT_EQ(model.batches.back().faces_after, h.full_faces);
  EXPECT_EQ(model.batches.back().vertices_after, h.full_vertices);
  EXPECT_EQ(model.batches.back().bytes_after, bytes_->size() - 12);
  for (size_t k = 1; k < model.batches.size(); ++k) {
    EXPECT_GT(model.batches[k].faces_after, model.batches[k - 1].faces_after);
    EXPECT_GT(model.batches[k].bytes_after, model.batches[k - 1].bytes_after);
    EXPECT_LE(model.batches[k].error_model_after, model.batches[k - 1].error_model_after);
  }
  EXPECT_EQ(model.etag.front(), '"');
}

TEST_F(ModelTest, RefusesDamagedAndTruncatedFiles) {
  std::vector<uint8_t> flipped = *bytes_;
  flipped[flipped.size() / 2] ^= 0x10;
  Result<std::shared_ptr<const Model>> m = index_model("x", "x.pm", flipped);
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().message().find("x.pm"), std::string::npos) << m.status().message();

  // A partial stream (cut after BASE) is valid for a client but not servable.
  Result<std::shared_ptr<const Model>> whole = index_model("x", "x.pm", *bytes_);
  ASSERT_TRUE(whole);
  std::vector<uint8_t> partial(bytes_->begin(), bytes_->begin() + (*whole)->unit_begin[2]);
  m = index_model("x", "x.pm", partial);
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().message().find("DONE"), std::string::npos) << m.status().message();

  std::vector<uint8_t> cut(bytes_->begin(), bytes_->end() - 5);
  EXPECT_FALSE(index_model("x", "x.pm", cut));
  EXPECT_FALSE(index_model("x", "x.pm", {}));
}

// Damage a CRC cannot see is refused when the model is indexed, before any client gets it.
TEST_F(ModelTest, RefusesStreamsWhoseSplitsDoNotRebuildTheHeadersMesh) {
  // A raw split whose vl is not beside its vs: named.
  EncodeOptions raw;
  raw.base_encoding = BaseEncoding::kRaw;
  raw.vsplit_encoding = VsplitEncoding::kRaw;
  const Mesh cube = test::subdivided_cube(6);
  Result<Quantizer> q = fit_quantizer(cube, 12);
  ASSERT_TRUE(q);
  Result<ProgressiveMesh> built = build_progressive_mesh(quantize(cube, *q), *q, fast_build_options());
  ASSERT_TRUE(built);
  ProgressiveMesh pm;
  Result<std::vector<uint8_t>> bytes = encode_pm_file(*built, raw, &pm);
  ASSERT_TRUE(bytes) << bytes.status().message();
  ASSERT_TRUE(index_model("x", "x.pm", *bytes)) << "the stream as encoded is fine";
  std::vector<uint8_t> broken = *bytes;
  const std::optional<test::BrokenSplit> split = test::break_last_raw_split(broken, pm);
  ASSERT_TRUE(split);
  Result<std::shared_ptr<const Model>> m = index_model("x", "x.pm", broken);
  ASSERT_FALSE(m);
  EXPECT_EQ(m.status().code(), StatusCode::kCorrupt) << m.status().message();
  const std::string named = "x.pm: vertex splits do not apply: vertex split " + std::to_string(split->split);
  EXPECT_EQ(m.status().message().rfind(named, 0), 0u) << m.status().message();

  // The header's checksum of another mesh (HEAD re-signed): the rebuilt mesh differs.
  std::vector<uint8_t> other = *bytes_;
  const size_t head = kPmSignature.size();
  other[head + 8 + 68] ^= 0x01;  // finest_checksum
  test::resign_chunk(other, head);
  m = index_model("x", "x.pm", other);
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().message().find("finest mesh checksum"), std::string::npos) << m.status().message();
}

TEST_F(ModelTest, CursorPlansFramesAndLimits) {
  std::shared_ptr<const Model> m = *index_model("cube", "cube.pm", *bytes_);
  const uint32_t batches = m->header.batch_count;
  // Whole stream: 0, 1, then one frame per batch, DONE with the last one.
  StreamCursor c(m, std::nullopt, {});
  std::vector<uint8_t> out;
  StreamFrame f;
  size_t frames = 0;
  while (c.next(&f) == StreamCursor::Next::kFrame) {
    out.insert(out.end(), f.data, f.data + f.size);
    c.sent(f);
    ++frames;
  }
  EXPECT_EQ(c.next(&f), StreamCursor::Next::kComplete);
  EXPECT_EQ(out, *bytes_);
  EXPECT_EQ(frames, 2 + batches);
  EXPECT_EQ(c.batches_sent(), batches);
  EXPECT_EQ(c.next_batch(), batches);

  // max_faces: stops after the first batch that reaches it.
  StreamLimits limits;
  limits.max_faces = m->batches[1].faces_after - 1;
  StreamCursor lim(m, std::nullopt, limits);
  while (lim.next(&f) == StreamCursor::Next::kFrame) lim.sent(f);
  EXPECT_EQ(lim.next(&f), StreamCursor::Next::kLimit);
  EXPECT_EQ(lim.batches_sent(), 2u);
  EXPECT_EQ(lim.next_batch(), 2u);

  // max_bytes: never past B, but HEAD and BASE always.
  limits = {};
  limits.max_bytes = 10;
  StreamCursor tiny(m, std::nullopt, limits);
  while (tiny.next(&f) == StreamCursor::Next::kFrame) tiny.sent(f);
  EXPECT_EQ(tiny.bytes_sent(), m->unit_begin[2]);
  EXPECT_EQ(tiny.batches_sent(), 0u);
  limits.max_bytes = m->batches[2].bytes_after;  // exactly three batches
  StreamCursor three(m, std::nullopt, limits);
  while (three.next(&f) == StreamCursor::Next::kFrame) three.sent(f);
  EXPECT_EQ(three.bytes_sent(), m->batches[2].bytes_after);
  EXPECT_EQ(three.batches_sent(), 3u);

  // Resume from batch k: the file's suffix from that batch's chunk on.
  const uint32_t k = 2;
  StreamCursor resume(m, k, {});
  out.clear();
  while (resume.next(&f) == StreamCursor::Next::kFrame) {
    out.insert(out.end(), f.data, f.data + f.size);
    resume.sent(f);
  }
  EXPECT_EQ(out, std::vector<uint8_t>(bytes_->begin() + m->unit_begin[m->batch_unit(k)], bytes_->end()));
  // From the last batch: DONE alone.
  StreamCursor done_only(m, batches, {});
  ASSERT_EQ(done_only.next(&f), StreamCursor::Next::kFrame);
  EXPECT_EQ(f.size, 12u);
  // From batch 0 (a client with the base and no batch): VSPL 0 on, no signature, HEAD or BASE.
  StreamCursor from_zero(m, 0u, {});
  ASSERT_EQ(from_zero.next(&f), StreamCursor::Next::kFrame);
  EXPECT_EQ(f.first_unit, m->batch_unit(0));
}

TEST_F(ModelTest, StoreLoadsPmRefusesBadFilesAndBuildsMeshes) {
  TempDir dir("store");
  test::write_file(dir.path() / "cube.pm", *bytes_);
  std::vector<uint8_t> bad = *bytes_;
  bad[40] ^= 1;
  test::write_file(dir.path() / "broken.pm", bad);
  test::write_file(dir.path() / "bad..name.pm", *bytes_);
  std::filesystem::copy_file(test::sample_path(), dir.path() / "lowres.ply");

  Result<std::shared_ptr<ModelStore>> store = ModelStore::open(store_options(dir.str()));
  ASSERT_TRUE(store) << store.status().message();
  const std::vector<ModelStore::Entry> list = (*store)->list();
  ASSERT_EQ(list.size(), 3u);  // bad..name.pm is left out
  EXPECT_EQ(list[0].id, "broken");
  EXPECT_EQ(list[0].state, ModelStore::State::kFailed);
  EXPECT_NE(list[0].error.find("broken.pm"), std::string::npos) << list[0].error;
  EXPECT_EQ(list[1].id, "cube");
  EXPECT_EQ(list[1].state, ModelStore::State::kReady);
  EXPECT_EQ(list[2].id, "lowres");
  EXPECT_EQ(list[2].state, ModelStore::State::kNotBuilt);
  EXPECT_TRUE((*store)->find("cube"));
  EXPECT_FALSE((*store)->find("broken"));

  std::promise<Result<std::shared_ptr<const Model>>> refused;
  (*store)->acquire("broken", [&](Result<std::shared_ptr<const Model>> r) { refused.set_value(r); });
  const Result<std::shared_ptr<const Model>> rr = refused.get_future().get();
  ASSERT_FALSE(rr);
  EXPECT_NE(rr.status().message().find("could not be loaded"), std::string::npos)
      << rr.status().message();

  std::promise<Result<std::shared_ptr<const Model>>> unknown;
  (*store)->acquire("nope", [&](Result<std::shared_ptr<const Model>> r) { unknown.set_value(r); });
  EXPECT_FALSE(unknown.get_future().get());

  // Two callers of a model being built both get it once built.
  std::promise<Result<std::shared_ptr<const Model>>> a, b;
  (*store)->acquire("lowres", [&](Result<std::shared_ptr<const Model>> r) { a.set_value(r); });
  (*store)->acquire("lowres", [&](Result<std::shared_ptr<const Model>> r) { b.set_value(r); });
  Result<std::shared_ptr<const Model>> ra = a.get_future().get();
  Result<std::shared_ptr<const Model>> rb = b.get_future().get();
  ASSERT_TRUE(ra) << ra.status().message();
  ASSERT_TRUE(rb);
  EXPECT_EQ(ra->get(), rb->get());  // one shared model, not a copy each
  EXPECT_EQ((*ra)->header.full_faces, 3674u);
  EXPECT_TRUE(std::filesystem::exists(dir.path() / ".pmcache" / "lowres.pm"));

  // A second store finds the fresh cache and loads it at once.
  Result<std::shared_ptr<ModelStore>> again = ModelStore::open(store_options(dir.str()));
  ASSERT_TRUE(again);
  EXPECT_TRUE((*again)->find("lowres"));
}

// The loader thread: open() returns before the models are loaded, a request waits for its
// model, and the model someone waits for is loaded next.
TEST_F(ModelTest, BackgroundLoaderServesWaitersAndLoadsTheWantedModelFirst) {
  TempDir dir("store-bg");
  for (const char* id : {"a", "b", "c"}) {
    test::write_file(dir.path() / (std::string(id) + ".pm"), *bytes_);
  }
  std::mutex mutex;
  std::vector<std::string> order;
  std::promise<void> a_started, release_a;
  std::shared_future<void> a_released = release_a.get_future().share();
  ModelStore::Options options = store_options(dir.str());
  options.load_in_background = true;
  options.load = [&](const std::string& id, const std::string& path) {
    {
      std::lock_guard lock(mutex);
      order.push_back(id);
    }
    if (id == "a") {  // "a" stands for a model that takes long to validate
      a_started.set_value();
      a_released.wait();
    }
    return load_model(id, path);
  };
  Result<std::shared_ptr<ModelStore>> store = ModelStore::open(options);
  ASSERT_TRUE(store) << store.status().message();
  a_started.get_future().wait();  // open() has returned while "a" is still loading
  for (const ModelStore::Entry& e : (*store)->list()) {
    EXPECT_EQ(e.state, ModelStore::State::kLoading) << e.id;
  }
  EXPECT_FALSE((*store)->find("c"));

  std::promise<Result<std::shared_ptr<const Model>>> got_c;
  (*store)->acquire("c", [&](Result<std::shared_ptr<const Model>> r) { got_c.set_value(r); });
  std::future<Result<std::shared_ptr<const Model>>> c_future = got_c.get_future();
  EXPECT_EQ(c_future.wait_for(std::chrono::milliseconds(50)), std::future_status::timeout);

  release_a.set_value();
  const Result<std::shared_ptr<const Model>> c = c_future.get();
  (*store)->wait_until_loaded();  // before any ASSERT: the loader uses this test's locals
  ASSERT_TRUE(c) << c.status().message();
  EXPECT_EQ((*c)->id, "c");
  EXPECT_EQ(order, (std::vector<std::string>{"a", "c", "b"}));
  for (const ModelStore::Entry& e : (*store)->list()) {
    EXPECT_EQ(e.state, ModelStore::State::kReady) << e.id;
  }
}

// With two loader threads, a model that takes long to validate holds back only its own
// thread: the others load meanwhile, and the models_loaded count waits for all of them.
TEST_F(ModelTest, TwoLoaderThreadsLoadAroundASlowModel) {
  TempDir dir("store-threads");
  for (const char* id : {"a", "b", "c"}) {
    test::write_file(dir.path() / (std::string(id) + ".pm"), *bytes_);
  }
  std::promise<void> a_started, release_a;
  std::shared_future<void> a_released = release_a.get_future().share();
  ModelStore::Options options = store_options(dir.str());
  options.load_in_background = true;
  options.load_threads = 2;
  options.load = [&](const std::string& id, const std::string& path) {
    if (id == "a") {
      a_started.set_value();
      a_released.wait();
    }
    return load_model(id, path);
  };
  Result<std::shared_ptr<ModelStore>> store = ModelStore::open(options);
  ASSERT_TRUE(store) << store.status().message();
  a_started.get_future().wait();
  // One thread is held in "a"; the other loads "b" and "c". (A bounded wait: with one thread
  // they would never load, and the test fails instead of hanging.)
  auto ready = [](const ModelStore::Entry& e) { return e.state == ModelStore::State::kReady; };
  std::vector<ModelStore::Entry> during = (*store)->list();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!(ready(during.at(1)) && ready(during.at(2))) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    during = (*store)->list();
  }
  release_a.set_value();
  (*store)->wait_until_loaded();  // before any ASSERT: the loaders use this test's locals
  ASSERT_EQ(during.size(), 3u);
  EXPECT_EQ(during[0].state, ModelStore::State::kLoading);  // "a", still held
  EXPECT_TRUE(ready(during[1])) << "b: " << model_state_name(during[1].state);
  EXPECT_TRUE(ready(during[2])) << "c: " << model_state_name(during[2].state);
  for (const ModelStore::Entry& e : (*store)->list()) {
    EXPECT_EQ(e.state, ModelStore::State::kReady) << e.id;
  }
}

// A cached build that no longer validates is rebuilt for the caller who waits for it.
TEST_F(ModelTest, CorruptCachedBuildIsRebuiltForItsWaiter) {
  TempDir dir("store-cache");
  std::filesystem::copy_file(test::sample_path(), dir.path() / "lowres.ply");
  std::filesystem::create_directories(dir.path() / ".pmcache");
  std::vector<uint8_t> bad = *bytes_;
  bad[40] ^= 1;
  test::write_file(dir.path() / ".pmcache" / "lowres.pm", bad);  // newer than the mesh

  ModelStore::Options options = store_options(dir.str());
  options.load_in_background = true;
  Result<std::shared_ptr<ModelStore>> store = ModelStore::open(options);
  ASSERT_TRUE(store) << store.status().message();
  std::promise<Result<std::shared_ptr<const Model>>> got;
  (*store)->acquire("lowres", [&](Result<std::shared_ptr<const Model>> r) { got.set_value(r); });
  const Result<std::shared_ptr<const Model>> m = got.get_future().get();
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ((*m)->header.full_faces, 3674u);  // the sample, not the cube of the corrupt file
}

TEST_F(ModelTest, RewritesForOlderFormatsAreSharedAndDroppedWhenUnusedOverTheBudget) {
  TempDir dir("store-rewrites");
  test::write_file(dir.path() / "cube.pm", *bytes_);
  ModelStore::Options options = store_options(dir.str());
  options.rewrite_cache_bytes = 0;  // keep no rewrite that no stream holds
  Result<std::shared_ptr<ModelStore>> opened = ModelStore::open(options);
  ASSERT_TRUE(opened) << opened.status().message();
  ModelStore& store = **opened;
  const auto get = [&store](uint16_t minor) {
    std::promise<std::shared_ptr<const Model>> got;
    store.acquire("cube", minor, [&got](Result<std::shared_ptr<const Model>> r) {
      EXPECT_TRUE(r) << r.status().message();
      got.set_value(r ? *r : nullptr);
    });
    return got.get_future().get();
  };
  const std::shared_ptr<const Model> original = store.find("cube");
  ASSERT_NE(original, nullptr);
  ASSERT_GE(original->minor_needed, 4);
  EXPECT_EQ(get(kPmVersionMinor), original);
  EXPECT_EQ(get(original->minor_needed), original);  // needs nothing newer: the file itself

  std::shared_ptr<const Model> a = get(2);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->header.version_minor, 2);
  EXPECT_LE(a->minor_needed, 2);
  EXPECT_EQ(a->header.finest_checksum, original->header.finest_checksum);
  EXPECT_EQ(a->header.batch_count, original->header.batch_count);
  EXPECT_EQ(get(2), a);  // kept while held
  EXPECT_EQ(store.rewrite_counts().done, 1u);
  EXPECT_EQ(store.rewrite_counts().bytes_held, a->bytes.size());

  a.reset();  // nobody streams the 1.2 copy any more: the next rewrite drops it
  std::shared_ptr<const Model> b = get(3);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(store.rewrite_counts().done, 2u);
  EXPECT_EQ(store.rewrite_counts().dropped, 1u);
  EXPECT_EQ(store.rewrite_counts().bytes_held, b->bytes.size());
  // Asked for again: rewritten again; the held 1.3 copy stays.
  std::shared_ptr<const Model> c = get(2);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(store.rewrite_counts().done, 3u);
  EXPECT_EQ(store.rewrite_counts().dropped, 1u);
  EXPECT_EQ(store.rewrite_counts().bytes_held, b->bytes.size() + c->bytes.size());
  EXPECT_EQ(store.rewrite_counts().failed, 0u);
}

TEST_F(ModelTest, ARewriteOutOfMemoryFailsItsCallersAndIsTriedAgainLater) {
  TempDir dir("store-rewrite-oom");
  test::write_file(dir.path() / "cube.pm", *bytes_);
  ModelStore::Options options = store_options(dir.str());
  options.rewrite_retry_after = std::chrono::milliseconds(0);
  Result<std::shared_ptr<ModelStore>> opened = ModelStore::open(options);
  ASSERT_TRUE(opened) << opened.status().message();
  ModelStore& store = **opened;
  const auto get = [&store](uint16_t minor) {
    std::promise<Result<std::shared_ptr<const Model>>> got;
    store.acquire("cube", minor, [&got](Result<std::shared_ptr<const Model>> r) { got.set_value(r); });
    return got.get_future().get();
  };
  {
    // The cube's mesh arrays are larger than this: the rewrite's decode cannot allocate them.
    test::FailAllocationsOver fail(1024);
    const Result<std::shared_ptr<const Model>> r = get(2);
    ASSERT_FALSE(r);
    EXPECT_NE(r.status().message().find("out of memory while rewriting"), std::string::npos)
        << r.status().message();
  }
  EXPECT_EQ(store.rewrite_counts().failed, 1u);
  // With memory again, the next request rewrites it (the retry delay is 0 here).
  const Result<std::shared_ptr<const Model>> again = get(2);
  ASSERT_TRUE(again) << again.status().message();
  EXPECT_EQ((*again)->header.version_minor, 2);
  EXPECT_EQ(store.rewrite_counts().done, 1u);
  EXPECT_EQ(store.find("cube")->header.finest_checksum, (*again)->header.finest_checksum);
}

TEST_F(ModelTest, ALoadOrBuildThatThrowsFailsThatModelOnly) {
  TempDir dir("store-throws");
  for (const char* id : {"big", "odd", "ok"}) {
    test::write_file(dir.path() / (std::string(id) + ".pm"), *bytes_);
  }
  std::filesystem::copy_file(test::sample_path(), dir.path() / "mesh.ply");
  ModelStore::Options options = store_options(dir.str());
  options.cache_dir = (dir.path() / "cache").string();
  options.load = [](const std::string& id, const std::string& path) -> Result<std::shared_ptr<const Model>> {
    if (id == "big" || id == "mesh") throw std::bad_alloc();
    if (id == "odd") throw std::runtime_error("something odd");
    return load_model(id, path);
  };
  Result<std::shared_ptr<ModelStore>> opened = ModelStore::open(options);
  ASSERT_TRUE(opened) << opened.status().message();
  ModelStore& store = **opened;
  std::promise<Result<std::shared_ptr<const Model>>> built;
  store.acquire("mesh", [&built](Result<std::shared_ptr<const Model>> r) { built.set_value(r); });
  const Result<std::shared_ptr<const Model>> mesh = built.get_future().get();
  ASSERT_FALSE(mesh);
  EXPECT_NE(mesh.status().message().find("out of memory while building"), std::string::npos)
      << mesh.status().message();
  std::map<std::string, ModelStore::Entry> by_id;
  for (const ModelStore::Entry& e : store.list()) by_id[e.id] = e;
  ASSERT_EQ(by_id.size(), 4u);
  EXPECT_EQ(by_id["ok"].state, ModelStore::State::kReady);
  EXPECT_EQ(by_id["big"].state, ModelStore::State::kFailed);
  EXPECT_NE(by_id["big"].error.find("out of memory while loading"), std::string::npos) << by_id["big"].error;
  EXPECT_EQ(by_id["odd"].state, ModelStore::State::kFailed);
  EXPECT_NE(by_id["odd"].error.find("something odd"), std::string::npos) << by_id["odd"].error;
  EXPECT_EQ(by_id["mesh"].state, ModelStore::State::kFailed);
}

TEST(ModelStoreTest, MissingFolderIsAnError) {
  Result<std::shared_ptr<ModelStore>> s = ModelStore::open(store_options("/nonexistent/pmstream-models"));
  ASSERT_FALSE(s);
  EXPECT_NE(s.status().message().find("/nonexistent/pmstream-models"), std::string::npos);
}

}  // namespace
}  // namespace pm
