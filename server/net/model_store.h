// The models of the models folder: .pm files loaded and validated (on loader threads, so that
// a server with large models listens at once), and mesh files (.ply .obj .stl .off .gltf .glb)
// built into .pm files in the cache folder on first use, on a background thread, with the
// build's progress in the logs. A loaded model is immutable and shared (shared_ptr) by every
// session that streams it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "server/net/model.h"

namespace pm {

class ModelStore : public std::enable_shared_from_this<ModelStore> {
 public:
  using LoadFn = std::function<Result<std::shared_ptr<const Model>>(const std::string& id,
                                                                    const std::string& path)>;

  struct Options {
    std::string models_dir;
    std::string cache_dir;  // empty: <models_dir>/.pmcache
    std::string spool_dir;  // ServerOptions::spool_dir
    bool verify_checksum = true;
    // Set: each model gets its stream image for this frame plan (model.h, stream_image.h).
    std::optional<uint64_t> image_frame_bytes;
    // Load and validate the .pm files (and fresh cached builds) on loader threads: open()
    // returns once the folder is scanned. A request for a model still loading waits for it,
    // and that model is loaded next. Off: open() returns when every model is loaded.
    bool load_in_background = false;
    // Loader threads (at most one per model to load; 0 is taken as 1). Validation applies
    // every split of a model once, a core's work: the server loads on as many threads as it
    // has I/O threads.
    unsigned load_threads = 1;
    // How a .pm file becomes a Model; empty: load_model(id, path, verify_checksum). Tests
    // replace it to hold a load back.
    LoadFn load;
    // Bytes of rewritten models (acquire with a format) kept for later streams. When a rewrite
    // ends over it, the least recently asked for ones that no stream holds are dropped (and
    // rewritten again if asked for again), so clients cannot fill the memory with rewrites.
    uint64_t rewrite_cache_bytes = uint64_t(1) << 30;
    // A rewrite that ran out of memory is tried again by a request that comes this long after
    // it (one that fails otherwise fails the same way every time, and is not).
    std::chrono::milliseconds rewrite_retry_after{10'000};
  };

  enum class State { kReady, kLoading, kNotBuilt, kBuilding, kFailed };

  struct Entry {
    std::string id;
    State state = State::kNotBuilt;
    std::string source;                  // the .pm or mesh file in the models folder
    std::shared_ptr<const Model> model;  // set when kReady
    std::string error;                   // why, when kFailed
  };

  using Done = std::function<void(Result<std::shared_ptr<const Model>>)>;

  // Scans models_dir (not its subfolders) and loads its .pm files, and the cached .pm of each
  // mesh file that is newer than the mesh, in id order (see Options::load_in_background). A
  // .pm that fails validation is logged and listed as failed, with the error; a cached .pm
  // that fails is rebuilt. A file whose name is not a valid model id is logged and left out.
  // When both id.pm and a mesh file of the same id exist, the .pm wins. Fails only if
  // models_dir is not a readable folder.
  static Result<std::shared_ptr<ModelStore>> open(const Options& options);

  // The ready model of `id`, or null (unknown, not built yet, failed).
  std::shared_ptr<const Model> find(const std::string& id) const;

  // Calls `done` with the model of `id`: right away (on this thread) if it is ready, unknown
  // (kInvalidArgument "unknown model") or failed before; otherwise from the loader or build
  // thread once the model is loaded or built, starting the build if needed (builds run one at
  // a time) or moving the model to the front of the loader's queue.
  void acquire(const std::string& id, Done done);

  // acquire(id, done), then, when the model needs a newer format than 1.format_minor (the
  // `format` a client asked for), its stream rewritten as 1.format_minor (transcode_pm): the
  // same meshes and batches in older encodings. Rewrites run one at a time on a thread of
  // their own, once per model and format (at most kPmVersionMinor copies of a model), and are
  // kept in memory; callers wait for the one they need.
  void acquire(const std::string& id, uint16_t format_minor, Done done);

  // Rewrites run so far (acquire with a format), by outcome.
  struct RewriteCounts {
    uint64_t done = 0, failed = 0, dropped = 0;
    uint64_t bytes_held = 0;  // of the rewritten models kept now
  };
  RewriteCounts rewrite_counts() const;

  // Waits until the loader threads have nothing left to load (at once if none ran).
  void wait_until_loaded() const;

  // Every model, sorted by id.
  std::vector<Entry> list() const;

  // Drops the callers still waiting for a build or a load, which are never called after this
  // returns (the server calls it before its io_context goes away), and stops the loader after
  // the model it is loading. A running build still finishes.
  void cancel_waiters();

  const std::string& cache_dir() const { return cache_dir_; }

 private:
  struct Slot {
    Entry entry;
    std::vector<Done> waiters;
    std::string load_path;  // the .pm to load, when kLoading: the source or the cached build
  };

  // A model rewritten for an older format, or the rewrite under way.
  struct Variant {
    std::shared_ptr<const Model> source;  // what it was rewritten from
    std::shared_ptr<const Model> model;   // set once ready
    std::string error;                    // set if the rewrite failed
    // Out of memory: another request may try again from then on (Options::rewrite_retry_after).
    std::optional<std::chrono::steady_clock::time_point> retry_from;
    bool running = false;
    uint64_t last_asked = 0;  // variant_clock_ when a caller last got it
    std::vector<Done> waiters;
  };
  using VariantKey = std::pair<std::string, uint16_t>;  // model id, format minor

  void acquire_variant(std::shared_ptr<const Model> source, uint16_t format_minor, Done done);
  void rewrite(std::shared_ptr<const Model> source, uint16_t format_minor);
  void drop_unused_variants_locked();
  void build(const std::string& id);
  void load_queued();  // a loader thread: loads load_queue_ until it is empty
  void start_build_locked(const std::string& id);
  // Stores the outcome of a load or build ("loaded", "built") and calls the slot's waiters.
  void settle_locked(const std::string& id, Slot& slot,
                     const Result<std::shared_ptr<const Model>>& result, const char* verb);

  std::string models_dir_;
  std::string cache_dir_;
  bool verify_checksum_ = true;
  LoadFn load_;
  mutable std::mutex mutex_;  // guards everything below; never held while loading or building
  std::map<std::string, Slot> slots_;
  std::deque<std::string> load_queue_;  // ids in kLoading not yet taken by a loader
  unsigned loaders_running_ = 0;
  unsigned loads_ready_ = 0, loads_failed_ = 0;  // for the models_loaded line
  std::chrono::steady_clock::time_point loads_started_;
  mutable std::condition_variable loader_done_;
  bool accepting_ = true;
  std::mutex build_mutex_;  // one build at a time: a build uses a whole core
  std::string spool_dir_;  // where load_ puts the models' bytes (rewritten ones too)
  // Taken after mutex_ when both are (a model's waiter may ask for a variant), never before.
  mutable std::mutex variant_mutex_;  // guards variants_ to rewrites_
  std::map<VariantKey, Variant> variants_;
  RewriteCounts rewrites_;
  uint64_t variant_clock_ = 0;
  uint64_t rewrite_cache_bytes_ = 0;
  std::chrono::milliseconds rewrite_retry_after_{0};
  bool variants_accepting_ = true;
  std::mutex rewrite_mutex_;  // one rewrite at a time
};

const char* model_state_name(ModelStore::State state);

}  // namespace pm
