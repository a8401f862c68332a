// pmstream-client fetch: stream one model from a server, refine it live, write LODs.
#include <unistd.h>

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "client/cli/cli_common.h"
#include "client/cli/commands.h"
#include "client/cli/lod_select.h"
#include "client/cli/lod_writer.h"
#include "client/net/byte_rate.h"
#include "client/net/fetch_args.h"
#include "client/net/http_fetch.h"
#include "client/net/stream_session.h"

namespace pm::cli {
namespace {

using net::FetchArgs;
using Clock = std::chrono::steady_clock;
constexpr const char* kCommand = "fetch";

struct SnapshotDone {
  double percent = 0;
  uint32_t faces = 0;    // of the LOD written
  double seconds = -1;   // since the start, when it was reached
  std::string path;
};

// What was written at the end.
struct OutputDone {
  std::string path;
  uint32_t vertices = 0, faces = 0;
  size_t vsplits = 0;
};

// Whether writing `target` needs the split records (keep_vsplits): every target but the whole
// mesh received may pick an LOD before the last split, which is then rebuilt from them.
bool needs_splits(const LodTarget& target) { return target.kind != LodTarget::Kind::kAll; }

// Writes the LOD of what `rx` received that `target` selects, as `decode` would from the same
// bytes. The LOD of every split received is the receiver's own mesh; an earlier one is rebuilt
// from the splits kept (needs_splits).
Result<OutputDone> write_target_lod(const net::StreamReceiver& rx, const LodTarget& target,
                                    const std::string& path, const std::string& context) {
  const PmHeader& h = *rx.header();
  const size_t received = rx.vsplits();
  const LodChoice choice = needs_splits(target) ? choose_lod(rx.pm(), target) : LodChoice{received, true};
  PM_ASSIGN_OR_RETURN(QuantizedMesh grid, choice.vsplits == received
                                              ? Result<QuantizedMesh>(rx.lod().to_mesh())
                                              : rebuild_lod(rx.pm(), choice.vsplits, context));
  if (rx.complete() && choice.vsplits == h.vsplit_count) {
    PM_RETURN_IF_ERROR(check_finest_checksum(grid, h.finest_checksum, context));
  }
  const uint32_t vertices = grid.vertex_count(), faces = grid.face_count();
  PM_RETURN_IF_ERROR(write_lod(std::move(grid), rx.pm(), path));
  return OutputDone{path, vertices, faces, choice.vsplits};
}

// Live progress on stderr, and snapshots written as their face counts are reached.
class FetchObserver : public net::StreamObserver {
 public:
  FetchObserver(const FetchArgs& args, bool progress) : args_(args), progress_(progress) {}

  void on_hello(const net::ServerHello& hello) override { hello_bytes_ = hello.bytes; }

  void on_payload(const net::StreamReceiver* rx, const net::PayloadEffect& /*effect*/,
                  uint64_t bytes) override {
    if (rx == nullptr || !rx->has_base()) return;
    const PmHeader& h = *rx->header();
    while (next_snapshot_ < args_.snapshots.size() && status_) {
      const double pct = args_.snapshots[next_snapshot_];
      const uint64_t target = uint64_t(pct / 100.0 * h.full_faces);
      if (rx->lod().face_count() < target) break;
      // The finest LOD with at most `target` faces is now known.
      LodTarget t;
      t.kind = pct >= 100 ? LodTarget::Kind::kAll : LodTarget::Kind::kMaxFaces;
      t.count = target;
      const std::string path = net::snapshot_path(args_.output, pct);
      Result<OutputDone> w = write_target_lod(*rx, t, path, args_.request.url.model);
      if (!w) {
        status_ = w.status();
        break;
      }
      snapshots_.push_back({pct, w->faces, seconds(), path});
      ++next_snapshot_;
    }
    if (progress_) draw(*rx, bytes);
  }

  void clear_line() const {
    if (progress_ && drawn_) std::fputs("\r\033[K", stderr);
  }

  const std::vector<SnapshotDone>& snapshots() const { return snapshots_; }
  const Status& status() const { return status_; }
  double seconds() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

 private:
  void draw(const net::StreamReceiver& rx, uint64_t bytes) {
    const Clock::time_point now = Clock::now();
    if (drawn_ && now - last_draw_ < std::chrono::milliseconds(100) && !rx.complete()) return;
    last_draw_ = now;
    drawn_ = true;
    const double s = seconds();
    std::fprintf(stderr, "\r%s / %s  %u of %u faces  error %.4g  %s/s\033[K",
                 net::format_bytes(double(bytes)).c_str(),
                 net::format_bytes(double(hello_bytes_)).c_str(), rx.lod().face_count(),
                 rx.header()->full_faces, rx.error_model(),
                 net::format_bytes(s > 0 ? double(bytes) / s : 0).c_str());
    std::fflush(stderr);
  }

  const FetchArgs& args_;
  const bool progress_;
  const Clock::time_point t0_ = Clock::now();
  Clock::time_point last_draw_;
  bool drawn_ = false;
  uint64_t hello_bytes_ = 0;
  size_t next_snapshot_ = 0;
  std::vector<SnapshotDone> snapshots_;
  Status status_;
};

double ms(double seconds) { return seconds < 0 ? -1 : seconds * 1000.0; }

void print_summary(const FetchArgs& a, const net::StreamResult& r, const FetchObserver& obs,
                   const std::optional<OutputDone>& out) {
  const double seconds = r.t_end > 0 ? r.t_end : obs.seconds();
  std::printf("%s: %s of %s, %u batches, format %s, rate cap %s\n", r.hello.model.c_str(),
              net::format_bytes(double(r.bytes)).c_str(),
              net::format_bytes(double(r.hello.bytes)).c_str(), r.batches, r.hello.version.c_str(),
              r.hello.rate ? (net::format_bytes(double(r.hello.rate)) + "/s").c_str() : "none");
  // A file download has no hello: its time is the response header's.
  std::printf("  %-11s %8.1f ms\n", net::is_file_url(a.request.url) ? "response" : "hello", ms(r.t_hello));
  std::printf("  first byte  %8.1f ms\n", ms(r.t_first_byte));
  std::printf("  base mesh   %8.1f ms\n", ms(r.t_base));
  for (const SnapshotDone& s : obs.snapshots()) {
    std::printf("  %5g %%     %8.1f ms  %u faces -> %s\n", s.percent, ms(s.seconds), s.faces,
                s.path.c_str());
  }
  for (size_t i = obs.snapshots().size(); i < a.snapshots.size(); ++i) {
    std::printf("  %5g %%     not reached\n", a.snapshots[i]);
  }
  std::printf("  end         %8.1f ms (%s)\n", ms(r.t_end),
              r.end_reason.empty() ? "no end message" : r.end_reason.c_str());
  std::printf("received %" PRIu64 " bytes in %.3f s (%s/s), %u connection%s, %u resume%s",
              r.bytes, seconds, net::format_bytes(seconds > 0 ? double(r.bytes) / seconds : 0).c_str(),
              r.connections, r.connections == 1 ? "" : "s", r.resumes, r.resumes == 1 ? "" : "s");
  if (r.redirects > 0) std::printf(", %u redirect%s", r.redirects, r.redirects == 1 ? "" : "s");
  std::printf("\n");
  if (r.complete) {
    std::printf("checksum ok (%u splits)\n", r.vsplits);
  } else {
    std::printf("partial: %u of %u splits\n", r.vsplits, r.vsplit_count);
  }
  if (out) {
    std::printf("wrote %s: %u vertices, %u faces (%zu of %u vertex splits)\n", out->path.c_str(),
                out->vertices, out->faces, out->vsplits, r.vsplit_count);
  }
}

void print_json(const FetchArgs& a, const net::StreamResult& r, const FetchObserver& obs,
                const std::optional<OutputDone>& out) {
  using nlohmann::json;
  const double seconds = r.t_end > 0 ? r.t_end : obs.seconds();
  json j = {{"model", r.hello.model},
            {"url", a.request.url.host_header + request_target(a.request.url, "")},
            {"version", r.hello.version},
            {"bytes", r.bytes},
            {"model_bytes", r.hello.bytes},
            {"seconds", seconds},
            {"rate_bytes_per_s", seconds > 0 ? double(r.bytes) / seconds : 0.0},
            {"rate_cap", r.hello.rate},
            {"batches", r.batches},
            {"vsplits", r.vsplits},
            {"vsplit_count", r.vsplit_count},
            {"complete", r.complete},
            {"checksum_ok", r.complete},
            {"end_reason", r.end_reason},
            {"connections", r.connections},
            {"resumes", r.resumes},
            {"redirects", r.redirects},
            {"hello_ms", ms(r.t_hello)},
            {"first_byte_ms", ms(r.t_first_byte)},
            {"base_ms", ms(r.t_base)},
            {"end_ms", ms(r.t_end)}};
  json snaps = json::array();
  for (const SnapshotDone& s : obs.snapshots()) {
    snaps.push_back({{"percent", s.percent}, {"faces", s.faces}, {"ms", ms(s.seconds)},
                     {"file", s.path}});
  }
  j["snapshots"] = snaps;
  if (out) {
    j["output"] = {{"file", out->path}, {"vertices", out->vertices}, {"faces", out->faces},
                   {"vsplits", out->vsplits}};
  }
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace

int run_fetch(const std::vector<std::string>& args) {
  Result<FetchArgs> parsed = net::parse_fetch_args(args);
  if (!parsed) return usage_error(kCommand, parsed.status().message());
  const FetchArgs& a = *parsed;
  if (a.help) {
    std::fputs(net::kFetchUsage, stdout);
    return kExitOk;
  }

  // A URL that names a .pm file is downloaded by GET (PROTOCOL.md 6.6), not streamed.
  const bool file = net::is_file_url(a.request.url);
  if (file && a.request.rate > 0) {
    return usage_error(kCommand, "--rate needs a stream URL (ws://HOST/v1/stream/ID): a .pm file "
                                 "is downloaded by HTTP GET, which the server does not pace");
  }
  std::shared_ptr<boost::asio::ssl::context> tls;
  if (a.request.url.tls || file) {
    // An http:// download may be redirected to https:// (a CDN): TLS set up for it too, and
    // if that fails, only such a redirect fails.
    Result<std::shared_ptr<boost::asio::ssl::context>> ctx = net::make_tls_context(a.insecure, a.ca_file);
    if (!ctx && a.request.url.tls) return fail(kCommand, ctx.status());
    if (ctx) tls = *ctx;
  }

  net::SessionOptions options;
  // The splits are kept only for an output or a snapshot short of the whole mesh received.
  options.keep_vsplits = !a.output.empty() && needs_splits(a.target);
  for (double pct : a.snapshots) options.keep_vsplits |= pct < 100;
  options.seed = uint64_t(Clock::now().time_since_epoch().count());
  FetchObserver observer(a, !a.quiet && !a.json && isatty(STDERR_FILENO));
  net::StreamResult result;
  Status output_status;
  std::optional<OutputDone> output;

  boost::asio::io_context ioc(1);
  const auto start = file ? net::start_http_fetch : net::start_stream_session;
  start(
      ioc, tls.get(), a.request, options, &observer,
      [&](const net::StreamResult& r, const net::StreamReceiver* rx) {
        result = r;
        if (!r.status || !observer.status() || a.output.empty() || rx == nullptr) return;
        // The receiver lives only during this call: write the output now.
        Result<OutputDone> w = write_target_lod(*rx, a.target, a.output, a.request.url.model);
        if (w) {
          output = *w;
        } else {
          output_status = w.status();
        }
      });
  ioc.run();
  observer.clear_line();

  if (!result.status) return fail(kCommand, result.status);
  if (!observer.status()) return fail(kCommand, observer.status());
  if (!output_status) return fail(kCommand, output_status);
  if (a.json) {
    print_json(a, result, observer, output);
  } else if (!a.quiet) {
    print_summary(a, result, observer, output);
  }
  return kExitOk;
}

}  // namespace pm::cli
