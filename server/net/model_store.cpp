#include "server/net/model_store.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <thread>

#include "server/net/log.h"
#include "server/net/model_bytes.h"
#include "server/net/model_id.h"
#include "proto/pm_transcode.h"
#include "server/precompute/precompute.h"

namespace pm {
namespace fs = std::filesystem;
namespace {

constexpr std::array<const char*, 6> kMeshExtensions = {".ply", ".obj", ".stl", ".off", ".gltf", ".glb"};

bool is_mesh_extension(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return std::find(kMeshExtensions.begin(), kMeshExtensions.end(), ext) != kMeshExtensions.end();
}

// True when `cached` exists and is at least as new as `source`.
bool is_fresh(const fs::path& cached, const fs::path& source) {
  std::error_code ec1, ec2;
  const auto c = fs::last_write_time(cached, ec1);
  const auto s = fs::last_write_time(source, ec2);
  return !ec1 && !ec2 && c >= s;
}

std::string model_fields(const Model& m) {
  char buf[192];
  std::snprintf(buf, sizeof buf, " bytes=%zu batches=%u faces=%u vertices=%u", m.bytes.size(),
                m.header.batch_count, m.header.full_faces, m.header.full_vertices);
  return buf;
}

// Runs a load, build or rewrite (each on a thread of its own), turning an exception into its
// error: running out of memory on one big model must fail that model, not end the server.
// *out_of_memory tells that case apart.
template <class Work>
Result<std::shared_ptr<const Model>> guarded(const char* what, Work&& work,
                                             bool* out_of_memory = nullptr) {
  try {
    return work();
  } catch (const std::bad_alloc&) {
    if (out_of_memory) *out_of_memory = true;
    return Status::internal(std::string("out of memory while ") + what);
  } catch (const std::exception& e) {
    return Status::internal(std::string(what) + ": " + e.what());
  }
}

}  // namespace

const char* model_state_name(ModelStore::State state) {
  switch (state) {
    case ModelStore::State::kReady: return "ready";
    case ModelStore::State::kLoading: return "loading";
    case ModelStore::State::kNotBuilt: return "not_built";
    case ModelStore::State::kBuilding: return "building";
    case ModelStore::State::kFailed: return "failed";
  }
  return "unknown";
}

Result<std::shared_ptr<ModelStore>> ModelStore::open(const Options& options) {
  std::error_code ec;
  if (!fs::is_directory(options.models_dir, ec)) {
    return Status::io_error(options.models_dir + ": not a folder");
  }
  auto store = std::shared_ptr<ModelStore>(new ModelStore());
  store->models_dir_ = options.models_dir;
  store->cache_dir_ = options.cache_dir.empty()
                          ? (fs::path(options.models_dir) / ".pmcache").string()
                          : options.cache_dir;
  store->verify_checksum_ = options.verify_checksum;
  store->rewrite_cache_bytes_ = options.rewrite_cache_bytes;
  store->rewrite_retry_after_ = options.rewrite_retry_after;
  store->load_ = options.load;
  if (!store->load_) {
    // The models' bytes go to unlinked files (model_bytes.h), by default in the cache folder if
    // it exists, else in the models folder; nothing is left on disk either way.
    std::string spool = options.spool_dir == "off"  ? std::string()
                        : !options.spool_dir.empty() ? options.spool_dir
                        : fs::is_directory(store->cache_dir_, ec) ? store->cache_dir_
                                                                   : options.models_dir;
    if (!spool.empty()) {
      if (const std::string problem = spool_problem(spool); !problem.empty()) {
        log_event(options.spool_dir.empty() ? LogLevel::kInfo : LogLevel::kWarn, "spool_unusable",
                  "dir=" + log_value(spool) + " problem=" + log_value(problem) +
                      " (models are held in memfds)");
        spool.clear();
      }
    }
    store->spool_dir_ = spool;
    store->load_ = [verify = options.verify_checksum, frames = options.image_frame_bytes,
                    spool = std::move(spool)](const std::string& id, const std::string& path) {
      return load_model(id, path, verify, frames, spool);
    };
  }

  // Sorted, so that logs, the load order and the choice between equal ids are deterministic.
  std::vector<fs::path> files;
  for (fs::directory_iterator it(options.models_dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code fec;
    if (it->is_regular_file(fec)) files.push_back(it->path());
  }
  if (ec) return Status::io_error(options.models_dir + ": " + ec.message());
  std::sort(files.begin(), files.end());

  for (const fs::path& p : files) {
    const std::string id = p.stem().string();
    const std::string ext = p.extension().string();
    const bool is_pm = ext == ".pm";
    if (!is_pm && !is_mesh_extension(ext)) continue;
    if (!is_valid_model_id(id)) {
      log_event(LogLevel::kWarn, "model_skipped",
                "file=" + log_value(p.string()) + " reason=\"name is not a valid model id\"");
      continue;
    }
    Slot slot;
    slot.entry.id = id;
    slot.entry.source = p.string();
    if (is_pm) {
      slot.entry.state = State::kLoading;
      slot.load_path = p.string();
      store->slots_[id] = std::move(slot);  // a .pm replaces a mesh of the same id
      continue;
    }
    if (store->slots_.count(id)) continue;  // the .pm (or an earlier mesh) wins
    const fs::path cached = fs::path(store->cache_dir_) / (id + ".pm");
    if (is_fresh(cached, p)) {
      slot.entry.state = State::kLoading;
      slot.load_path = cached.string();
    }
    store->slots_[id] = std::move(slot);
  }
  for (const auto& [id, slot] : store->slots_) {
    if (slot.entry.state == State::kLoading) store->load_queue_.push_back(id);
  }
  log_event(LogLevel::kInfo, "models_scanned",
            "dir=" + log_value(options.models_dir) + " models=" + std::to_string(store->slots_.size()) +
                " to_load=" + std::to_string(store->load_queue_.size()));
  if (!store->load_queue_.empty()) {
    const size_t threads =
        std::clamp<size_t>(options.load_threads, 1, store->load_queue_.size());
    store->loaders_running_ = unsigned(threads);
    store->loads_started_ = std::chrono::steady_clock::now();
    // Detached like a build: each thread owns a reference to the store.
    for (size_t i = 0; i < threads; ++i) {
      std::thread([self = store] { self->load_queued(); }).detach();
    }
    if (!options.load_in_background) store->wait_until_loaded();
  }
  return store;
}

void ModelStore::wait_until_loaded() const {
  std::unique_lock lock(mutex_);
  loader_done_.wait(lock, [this] { return loaders_running_ == 0; });
}

void ModelStore::load_queued() {
  for (;;) {
    std::string id, path;
    {
      std::lock_guard lock(mutex_);
      if (load_queue_.empty() || !accepting_) break;
      id = std::move(load_queue_.front());
      load_queue_.pop_front();
      path = slots_.at(id).load_path;
    }
    const auto t0 = std::chrono::steady_clock::now();
    Result<std::shared_ptr<const Model>> m = guarded("loading", [&] { return load_(id, path); });
    const double ms = std::chrono::duration<double, std::milli>(
        std::chrono::steady_clock::now() - t0).count();
    char t[32];
    std::snprintf(t, sizeof t, " load_ms=%.1f", ms);

    // Waiters are called under the lock so that cancel_waiters() can promise none runs later.
    std::lock_guard lock(mutex_);
    Slot& slot = slots_.at(id);
    const bool is_cache = path != slot.entry.source;
    if (m) {
      ++loads_ready_;
      log_event(LogLevel::kInfo, "model_loaded",
                "model=" + id + (is_cache ? " cached=" + log_value(path) : std::string()) +
                    model_fields(**m) + t);
    } else if (is_cache) {
      log_event(LogLevel::kWarn, "cache_refused",
                "model=" + id + " error=" + log_value(m.status().message()) + " action=rebuild");
      slot.entry.state = State::kNotBuilt;
      if (!slot.waiters.empty() && accepting_) start_build_locked(id);
      continue;
    } else {
      ++loads_failed_;
      log_event(LogLevel::kError, "model_refused",
                "model=" + id + " error=" + log_value(m.status().message()));
    }
    settle_locked(id, slot, m, "loaded");
  }
  std::lock_guard lock(mutex_);
  if (--loaders_running_ > 0) return;  // the last loader to finish reports
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - loads_started_).count();
  char fields[96];
  std::snprintf(fields, sizeof fields, "ready=%u failed=%u left=%zu seconds=%.2f", loads_ready_,
                loads_failed_, load_queue_.size(), s);
  log_event(LogLevel::kInfo, "models_loaded", fields);
  loader_done_.notify_all();
}

std::shared_ptr<const Model> ModelStore::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto it = slots_.find(id);
  return it == slots_.end() ? nullptr : it->second.entry.model;
}

void ModelStore::acquire(const std::string& id, Done done) {
  std::unique_lock lock(mutex_);
  const auto it = slots_.find(id);
  if (it == slots_.end()) {
    lock.unlock();
    done(Status::invalid_argument("unknown model '" + id + "'"));
    return;
  }
  Entry& e = it->second.entry;
  switch (e.state) {
    case State::kReady: {
      std::shared_ptr<const Model> m = e.model;
      lock.unlock();
      done(std::move(m));
      return;
    }
    case State::kFailed: {
      const std::string error = e.error;
      const bool is_pm = fs::path(e.source).extension() == ".pm";
      lock.unlock();
      done(Status::unsupported("model '" + id + "' could not be " + (is_pm ? "loaded: " : "built: ") +
                               error));
      return;
    }
    case State::kLoading: {
      it->second.waiters.push_back(std::move(done));
      // Someone waits for it: load it next (unless a loader has it already).
      const auto q = std::find(load_queue_.begin(), load_queue_.end(), id);
      if (q != load_queue_.end() && q != load_queue_.begin()) {
        load_queue_.erase(q);
        load_queue_.push_front(id);
      }
      return;
    }
    case State::kBuilding:
      it->second.waiters.push_back(std::move(done));
      return;
    case State::kNotBuilt:
      it->second.waiters.push_back(std::move(done));
      start_build_locked(id);
      return;
  }
}

void ModelStore::acquire(const std::string& id, uint16_t format_minor, Done done) {
  acquire(id, [self = shared_from_this(), format_minor,
               done = std::move(done)](Result<std::shared_ptr<const Model>> m) mutable {
    if (!m || (*m)->minor_needed <= format_minor) return done(std::move(m));
    self->acquire_variant(std::move(*m), format_minor, std::move(done));
  });
}

void ModelStore::acquire_variant(std::shared_ptr<const Model> source, uint16_t format_minor,
                                 Done done) {
  std::unique_lock lock(variant_mutex_);
  if (!variants_accepting_) return;  // cancel_waiters() ran: like a dropped waiter
  Variant& v = variants_[{source->id, format_minor}];
  if (v.source != source && !v.running) {
    v = Variant{};
    v.source = source;
  }
  if (v.model) {
    std::shared_ptr<const Model> m = v.model;
    v.last_asked = ++variant_clock_;
    lock.unlock();
    return done(std::move(m));
  }
  if (!v.error.empty() && v.retry_from && !v.running &&
      std::chrono::steady_clock::now() >= *v.retry_from) {
    v.error.clear();  // out of memory last time: try again
    v.retry_from.reset();
  }
  if (!v.error.empty()) {
    const std::string error = v.error;
    lock.unlock();
    return done(Status::unsupported("model '" + source->id + "' could not be rewritten as format " +
                                    version_string(kPmVersionMajor, format_minor) + ": " + error));
  }
  v.waiters.push_back(std::move(done));
  if (v.running) return;
  v.running = true;
  // Detached like a build: the thread owns a reference to the store.
  std::thread([self = shared_from_this(), source = std::move(source), format_minor] {
    self->rewrite(source, format_minor);
  }).detach();
}

ModelStore::RewriteCounts ModelStore::rewrite_counts() const {
  std::lock_guard lock(variant_mutex_);
  RewriteCounts c = rewrites_;
  for (const auto& [key, v] : variants_) c.bytes_held += v.model ? v.model->bytes.size() : 0;
  return c;
}

void ModelStore::drop_unused_variants_locked() {
  // Held bytes only grow when a rewrite ends, so trimming here bounds them by the budget plus
  // what streams hold. Waiters of the new one are not served yet, so it is spared explicitly.
  uint64_t held = 0;
  for (const auto& [key, v] : variants_) held += v.model ? v.model->bytes.size() : 0;
  while (held > rewrite_cache_bytes_) {
    auto victim = variants_.end();
    for (auto it = variants_.begin(); it != variants_.end(); ++it) {
      const Variant& v = it->second;
      // use_count 1: only this cache holds it, no stream is sending it.
      const bool unused = v.model && v.model.use_count() == 1 && v.last_asked != variant_clock_;
      if (unused && (victim == variants_.end() || v.last_asked < victim->second.last_asked)) victim = it;
    }
    if (victim == variants_.end()) break;
    const uint64_t size = victim->second.model->bytes.size();
    log_event(LogLevel::kInfo, "rewrite_dropped",
              "model=" + victim->first.first + " format=" +
                  version_string(kPmVersionMajor, victim->first.second) + " bytes=" +
                  std::to_string(size));
    held -= size;
    ++rewrites_.dropped;
    variants_.erase(victim);
  }
}

void ModelStore::rewrite(std::shared_ptr<const Model> source, uint16_t format_minor) {
  std::lock_guard one_at_a_time(rewrite_mutex_);
  const std::string format = version_string(kPmVersionMajor, format_minor);
  const std::string fields = "model=" + source->id + " format=" + format;
  log_event(LogLevel::kInfo, "rewrite_start", fields + " from=" +
                                                  version_string(kPmVersionMajor, source->minor_needed));
  const auto t0 = std::chrono::steady_clock::now();
  bool out_of_memory = false;
  Result<std::shared_ptr<const Model>> result = guarded("rewriting", [&]() -> Result<std::shared_ptr<const Model>> {
    PM_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes,
                        transcode_pm(source->bytes.data(), source->bytes.size(), format_minor));
    // No stream image: rewrites are for the few old clients, and go out frame by frame.
    return index_model(source->id, source->path + " as format " + format, std::move(bytes),
                       verify_checksum_, std::nullopt, spool_dir_);
  }, &out_of_memory);
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, " seconds=%.2f",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (result) {
    log_event(LogLevel::kInfo, "rewrite_done", fields + model_fields(**result) + seconds);
  } else {
    log_event(LogLevel::kError, "rewrite_failed",
              fields + " error=" + log_value(result.status().message()));
  }

  // Waiters are called under the lock so that cancel_waiters() can promise none runs later.
  std::lock_guard lock(variant_mutex_);
  Variant& v = variants_[{source->id, format_minor}];
  v.running = false;
  if (result) {
    v.model = *result;
    v.last_asked = ++variant_clock_;
    ++rewrites_.done;
    drop_unused_variants_locked();
  } else {
    v.error = result.status().message();
    if (out_of_memory) v.retry_from = std::chrono::steady_clock::now() + rewrite_retry_after_;
    ++rewrites_.failed;
  }
  std::vector<Done> waiters = std::move(v.waiters);
  v.waiters.clear();
  if (!variants_accepting_) return;
  for (Done& w : waiters) {
    if (result) {
      w(*result);
    } else {
      w(Status::unsupported("model '" + source->id + "' could not be rewritten as format " +
                            format + ": " + v.error));
    }
  }
}

void ModelStore::start_build_locked(const std::string& id) {
  slots_.at(id).entry.state = State::kBuilding;
  // Detached: the thread owns a reference to the store, so it may outlive the server.
  std::thread([self = shared_from_this(), id] { self->build(id); }).detach();
}

void ModelStore::build(const std::string& id) {
  std::lock_guard build_lock(build_mutex_);
  std::string source;
  {
    std::lock_guard lock(mutex_);
    source = slots_.at(id).entry.source;
  }
  const fs::path out = fs::path(cache_dir_) / (id + ".pm");
  log_event(LogLevel::kInfo, "build_start",
            "model=" + id + " source=" + log_value(source) + " output=" + log_value(out.string()));

  Result<std::shared_ptr<const Model>> result = Status::internal("not built");
  std::error_code ec;
  fs::create_directories(cache_dir_, ec);
  if (ec) {
    result = Status::io_error(cache_dir_ + ": cannot create the cache folder: " + ec.message());
  } else {
    PrecomputeOptions options;
    options.input = source;
    options.output = out.string();
    PrecomputeReport report;
    // Log each stage's start and every quarter of it, not every callback.
    std::string stage_seen;
    int quarter_seen = -1;
    const auto progress = [&](const char* stage, double f) {
      const int quarter = int(f * 4);
      if (stage != stage_seen) {
        stage_seen = stage;
        quarter_seen = -1;
      }
      if (quarter == quarter_seen) return;
      quarter_seen = quarter;
      char fields[128];
      std::snprintf(fields, sizeof fields, " stage=%s done=%d%%", stage, quarter * 25);
      log_event(LogLevel::kInfo, "build_progress", "model=" + id + fields);
    };
    result = guarded("building", [&]() -> Result<std::shared_ptr<const Model>> {
      PM_RETURN_IF_ERROR(run_precompute(options, &report, progress));
      return load_(id, out.string());
    });
    if (result) {
      char fields[64];
      std::snprintf(fields, sizeof fields, " seconds=%.2f", report.seconds.total());
      // What the mesh file had that the stream does not carry (normals, texture coordinates...).
      std::string ignored;
      for (const std::string& what : report.ignored) ignored += (ignored.empty() ? "" : ", ") + what;
      log_event(LogLevel::kInfo, "build_done", "model=" + id + model_fields(**result) + fields +
                                                   (ignored.empty() ? "" : " ignored=" + log_value(ignored)));
    }
  }
  if (!result) {
    log_event(LogLevel::kError, "build_failed",
              "model=" + id + " error=" + log_value(result.status().message()));
  }

  // Waiters are called under the lock so that cancel_waiters() can promise none runs later.
  std::lock_guard lock(mutex_);
  Slot& slot = slots_.at(id);
  settle_locked(id, slot, result, "built");
}

void ModelStore::settle_locked(const std::string& id, Slot& slot,
                               const Result<std::shared_ptr<const Model>>& result,
                               const char* verb) {
  if (result) {
    slot.entry.state = State::kReady;
    slot.entry.model = *result;
  } else {
    slot.entry.state = State::kFailed;
    slot.entry.error = result.status().message();
  }
  std::vector<Done> waiters = std::move(slot.waiters);
  slot.waiters.clear();
  if (!accepting_) return;
  for (Done& w : waiters) {
    if (result) {
      w(*result);
    } else {
      w(Status::unsupported("model '" + id + "' could not be " + verb + ": " + slot.entry.error));
    }
  }
}

std::vector<ModelStore::Entry> ModelStore::list() const {
  std::lock_guard lock(mutex_);
  std::vector<Entry> out;
  out.reserve(slots_.size());
  for (const auto& [id, slot] : slots_) out.push_back(slot.entry);
  return out;
}

void ModelStore::cancel_waiters() {
  std::lock_guard lock(mutex_);
  accepting_ = false;
  for (auto& [id, slot] : slots_) slot.waiters.clear();
  std::lock_guard variant_lock(variant_mutex_);
  variants_accepting_ = false;
  for (auto& [key, variant] : variants_) variant.waiters.clear();
}

}  // namespace pm
