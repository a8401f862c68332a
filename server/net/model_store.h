// The models of the models folder: .pm files loaded and validated at start, and mesh files
// (.ply .obj .stl .gltf .glb) built into .pm files in the cache folder on first use, on a
// background thread, with the build's progress in the logs. A loaded model is immutable and
// shared (shared_ptr) by every session that streams it.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "server/net/model.h"

namespace pm {

class ModelStore : public std::enable_shared_from_this<ModelStore> {
 public:
  struct Options {
    std::string models_dir;
    std::string cache_dir;  // empty: <models_dir>/.pmcache
    bool verify_checksum = true;
  };

  enum class State { kReady, kNotBuilt, kBuilding, kFailed };

  struct Entry {
    std::string id;
    State state = State::kNotBuilt;
    std::string source;                  // the .pm or mesh file in the models folder
    std::shared_ptr<const Model> model;  // set when kReady
    std::string error;                   // why, when kFailed
  };

  using Done = std::function<void(Result<std::shared_ptr<const Model>>)>;

  // Scans models_dir (not its subfolders). A .pm file that fails validation is logged and left
  // out; so is a file whose name is not a valid model id. When both id.pm and a mesh file of
  // the same id exist, the .pm wins. A mesh whose cached .pm is newer than it is loaded now.
  // Fails only if models_dir is not a readable folder.
  static Result<std::shared_ptr<ModelStore>> open(const Options& options);

  // The ready model of `id`, or null (unknown, not built yet, failed).
  std::shared_ptr<const Model> find(const std::string& id) const;

  // Calls `done` with the model of `id`: right away (on this thread) if it is ready, unknown
  // (kInvalidArgument "unknown model") or failed before; otherwise from the build thread
  // once the build ends, starting the build if needed. Builds run one at a time.
  void acquire(const std::string& id, Done done);

  // Every model, sorted by id.
  std::vector<Entry> list() const;

  // Drops the callers still waiting for a build, which are never called after this returns
  // (the server calls it before its io_context goes away). A running build still finishes.
  void cancel_waiters();

  const std::string& cache_dir() const { return cache_dir_; }

 private:
  struct Slot {
    Entry entry;
    std::vector<Done> waiters;
  };

  void build(const std::string& id);

  std::string models_dir_;
  std::string cache_dir_;
  bool verify_checksum_ = true;
  mutable std::mutex mutex_;  // guards slots_ and accepting_; never held while building
  std::map<std::string, Slot> slots_;
  bool accepting_ = true;
  std::mutex build_mutex_;  // one build at a time: a build uses a whole core
};

const char* model_state_name(ModelStore::State state);

}  // namespace pm
