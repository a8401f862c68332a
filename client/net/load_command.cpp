// pmstream-client load: many concurrent streaming sessions on a few event loops, to measure a
// server. Each session is a StreamSession on its own strand; there is one event loop per
// --threads thread and a client slot stays on one of them (slot i on loop i mod T), so no
// handler wakes another thread and 1,000+ sessions cost sockets and buffers, not threads.
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

#include "client/cli/cli_common.h"
#include "client/cli/commands.h"
#include "client/net/http_fetch.h"
#include "client/net/load_args.h"
#include "client/net/load_report.h"
#include "client/net/stream_session.h"
#include "common/peak_rss.h"

namespace pm::cli {
namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kCommand = "load";

// One socket per session: lift the soft descriptor limit to the hard one.
uint64_t raise_fd_limit() {
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) != 0) return 0;
  if (lim.rlim_cur < lim.rlim_max) {
    rlimit raised = lim;
    raised.rlim_cur = lim.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) lim = raised;
  }
  return uint64_t(lim.rlim_cur);
}

double cpu_seconds(const timeval& t) { return double(t.tv_sec) + double(t.tv_usec) * 1e-6; }

class LoadRunner {
 public:
  LoadRunner(const net::LoadArgs& args, boost::asio::ssl::context* tls)
      : args_(args), tls_(tls) {
    // Concurrency hint 1: each loop is run by one thread.
    for (uint32_t i = 0; i < std::max<uint32_t>(1, args.threads); ++i) {
      iocs_.push_back(std::make_unique<boost::asio::io_context>(1));
    }
  }

  net::LoadReport run() {
    rusage before{};
    getrusage(RUSAGE_SELF, &before);
    t0_ = Clock::now();
    last_end_ = t0_;
    deadline_ = t0_ + std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double>(args_.duration));
    // Session starts spread evenly over the ramp. Those due at once claim their first stream
    // here, before any session runs: with --streams M and --reuse-connection, a slot whose
    // thread started late would otherwise find every stream taken by the others' connections.
    timers_.reserve(args_.clients);
    for (uint32_t slot = 0; slot < args_.clients; ++slot) {
      const double at = args_.clients > 1 ? args_.ramp * slot / args_.clients : 0;
      if (at == 0) {
        uint64_t index = 0;
        if (!claim_stream(&index)) break;
        boost::asio::post(ioc_of(slot), [this, slot, index] { start_stream(slot, index); });
        continue;
      }
      auto& timer = timers_.emplace_back(std::make_unique<boost::asio::steady_timer>(ioc_of(slot)));
      timer->expires_after(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(at)));
      timer->async_wait([this, slot](boost::system::error_code) { next_stream(slot); });
    }
    std::vector<std::thread> threads;
    for (size_t i = 1; i < iocs_.size(); ++i) threads.emplace_back([this, i] { run_loop(i); });
    run_loop(0);
    for (std::thread& t : threads) t.join();
    // A handler that threw (out of memory with thousands of sessions) stopped the run: report
    // it as the command's error instead of ending the process from a worker thread.
    if (failure_) std::rethrow_exception(failure_);

    rusage after{};
    getrusage(RUSAGE_SELF, &after);
    net::LoadReport report;
    report.totals = std::move(totals_);
    report.clients = args_.clients;
    report.threads = args_.threads;
    report.discard = args_.discard;
    report.seconds = std::chrono::duration<double>(last_end_ - t0_).count();
    report.cpu_user = cpu_seconds(after.ru_utime) - cpu_seconds(before.ru_utime);
    report.cpu_system = cpu_seconds(after.ru_stime) - cpu_seconds(before.ru_stime);
    report.max_rss_mb = double(peak_rss_bytes()) / (1 << 20);
    return report;
  }

 private:
  // Runs io_context i; the first exception a handler throws stops every loop and is kept.
  void run_loop(size_t i) {
    try {
      iocs_[i]->run();
    } catch (...) {
      {
        std::lock_guard lock(failure_mutex_);
        if (!failure_) failure_ = std::current_exception();
      }
      for (const auto& ioc : iocs_) ioc->stop();
    }
  }

  // Claims the index of one more stream; false once the run is over.
  bool claim_stream(uint64_t* index) {
    if (args_.duration > 0) {
      if (Clock::now() >= deadline_) return false;
      *index = started_.fetch_add(1);
      return true;
    }
    *index = started_.fetch_add(1);
    return *index < args_.streams;
  }

  boost::asio::io_context& ioc_of(uint32_t slot) { return *iocs_[slot % iocs_.size()]; }

  // Starts a session for one client slot, unless the run is over. With --reuse-connection the
  // session runs the slot's streams one after another on its WebSocket for as long as it can;
  // a new session (connection) only follows one that failed or lost its connection.
  void next_stream(uint32_t slot) {
    uint64_t index = 0;
    if (claim_stream(&index)) start_stream(slot, index);
  }

  // Starts the session of stream `index` (claimed) for the slot.
  void start_stream(uint32_t slot, uint64_t index) {
    net::SessionOptions options;
    options.decode = !args_.discard;
    options.discard_read_bytes = net::discard_read_bytes_for(args_.clients);
    options.drop_probability = args_.drop;
    options.seed = args_.seed * 0x9E3779B97F4A7C15ull + index;
    if (args_.reuse_connection) {
      options.again = [this] {
        uint64_t ignored = 0;
        return claim_stream(&ignored);
      };
    }
    // A URL that names a .pm file: HTTP downloads of it (a web server's or CDN's delivery).
    const auto start = net::is_file_url(args_.request.url) ? net::start_http_fetch : net::start_stream_session;
    start(ioc_of(slot), tls_, args_.request, options, nullptr,
          [this, slot](const net::StreamResult& r, const net::StreamReceiver*) {
            {
              std::lock_guard<std::mutex> lock(mu_);
              totals_.add(r);
              last_end_ = Clock::now();
            }
            if (!r.reusable) next_stream(slot);
          });
  }

  const net::LoadArgs& args_;
  boost::asio::ssl::context* tls_;
  std::vector<std::unique_ptr<boost::asio::io_context>> iocs_;  // one per thread
  std::mutex failure_mutex_;
  std::exception_ptr failure_;  // the first handler exception, rethrown by run()
  std::vector<std::unique_ptr<boost::asio::steady_timer>> timers_;
  std::atomic<uint64_t> started_{0};
  Clock::time_point t0_, deadline_;
  std::mutex mu_;
  net::LoadTotals totals_;      // guarded by mu_
  Clock::time_point last_end_;  // guarded by mu_
};

}  // namespace

int run_load(const std::vector<std::string>& args) {
  Result<net::LoadArgs> parsed = net::parse_load_args(args);
  if (!parsed) return usage_error(kCommand, parsed.status().message());
  const net::LoadArgs& a = *parsed;
  if (a.help) {
    std::fputs(net::kLoadUsage, stdout);
    return kExitOk;
  }
  const uint64_t fd_limit = raise_fd_limit();
  if (fd_limit != 0 && fd_limit < uint64_t(a.clients) + 16) {
    std::fprintf(stderr,
                 "%s %s: warning: the descriptor limit (%llu) is below --clients %u; some "
                 "connections will fail\n",
                 kProgram, kCommand, static_cast<unsigned long long>(fd_limit), a.clients);
  }
  std::shared_ptr<boost::asio::ssl::context> tls;
  const bool file = net::is_file_url(a.request.url);
  if (a.request.url.tls || file) {
    // A download may be redirected to https: TLS set up for it too (see fetch_command.cpp).
    Result<std::shared_ptr<boost::asio::ssl::context>> ctx = net::make_tls_context(a.insecure, a.ca_file);
    if (!ctx && a.request.url.tls) return fail(kCommand, ctx.status());
    if (ctx) tls = *ctx;
  }

  LoadRunner runner(a, tls.get());
  net::LoadReport report;
  try {
    report = runner.run();
  } catch (const std::bad_alloc&) {
    // Thrown in a session's handler and carried out of the event loops by run().
    return fail(kCommand, Status::internal(
                              "out of memory with " + std::to_string(a.clients) + " sessions" +
                              (a.discard ? "" : " that each decode their model's mesh: fewer --clients, or --discard")));
  }
  report.fd_limit = fd_limit;
  const bool all_ok = report.totals.sessions_failed == 0;
  const std::string text = a.json ? net::load_report_json(report) : net::load_report_text(report);
  std::fputs(text.c_str(), stdout);
  if (a.json) std::fputs("\n", stdout);
  if (!all_ok) {
    std::fprintf(stderr, "%s %s: %llu of %llu streams failed\n", kProgram, kCommand,
                 static_cast<unsigned long long>(report.totals.sessions_failed),
                 static_cast<unsigned long long>(report.totals.sessions_failed +
                                                 report.totals.sessions_ok));
    return kExitInputError;
  }
  return kExitOk;
}

}  // namespace pm::cli
