#include "server/net/server.h"

#include <boost/asio/ip/address.hpp>
#include <boost/asio/post.hpp>
#include <algorithm>
#include <csignal>
#include <exception>
#include <filesystem>

#include "server/net/log.h"

namespace pm {

namespace net = boost::asio;
namespace ssl = boost::asio::ssl;

namespace {

Result<std::unique_ptr<ssl::context>> make_tls_context(const ServerOptions& o) {
  auto tls = std::make_unique<ssl::context>(ssl::context::tls_server);
  tls->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                   ssl::context::no_sslv3 | ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 |
                   ssl::context::single_dh_use);
  boost::system::error_code ec;
  tls->use_certificate_chain_file(o.tls_cert, ec);
  if (ec) {
    return Status::io_error(o.tls_cert + ": cannot load the TLS certificate: " + ec.message());
  }
  tls->use_private_key_file(o.tls_key, ssl::context::pem, ec);
  if (ec) {
    return Status::io_error(o.tls_key + ": cannot load the TLS key: " + ec.message());
  }
  return tls;
}

}  // namespace

Server::Server(std::shared_ptr<ServerContext> ctx) : ctx_(std::move(ctx)) {
  // sendfile(2) has no MSG_NOSIGNAL: a peer gone mid-frame must be an EPIPE, not a SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  // Concurrency hint 1: each io_context is run by one thread (other threads still post to it).
  for (unsigned i = 0; i < ctx_->options.threads; ++i) {
    iocs_.push_back(std::make_unique<net::io_context>(1));
  }
}

Result<std::unique_ptr<Server>> Server::create(const ServerOptions& options) {
  auto ctx = std::make_shared<ServerContext>();
  ctx->options = options;
  if (ctx->options.threads == 0) {
    ctx->options.threads = std::max(1u, std::thread::hardware_concurrency());
  }
  set_log_level(options.log_level);
  if (!options.tls_cert.empty()) {
    PM_ASSIGN_OR_RETURN(ctx->tls, make_tls_context(options));
  }
  ModelStore::Options store_options;
  store_options.models_dir = options.models_dir;
  store_options.cache_dir = options.cache_dir;
  store_options.spool_dir = options.spool_dir;
  store_options.rewrite_cache_bytes = options.rewrite_cache_bytes;
  store_options.load = options.load_model;
  // Listen at once: validating a large .pm applies every split (seconds for millions of faces).
  store_options.load_in_background = true;
  // One loader per I/O thread, at most 8: each holds a whole model's finest mesh while it
  // validates it.
  store_options.load_threads = std::min(ctx->options.threads, 8u);
  // Whole unshaped streams go out with one sendfile from each model's stream image.
  if (options.sendfile != SendfileMode::kOff) store_options.image_frame_bytes = options.max_frame_bytes;
  PM_ASSIGN_OR_RETURN(ctx->store, ModelStore::open(store_options));
  if (!options.web_dir.empty()) {
    PM_ASSIGN_OR_RETURN(WebFiles web, WebFiles::load(options.web_dir));
    ctx->web = std::make_unique<const WebFiles>(std::move(web));
  }

  boost::system::error_code ec;
  const net::ip::address address = net::ip::make_address(options.host, ec);
  if (ec) return Status::invalid_argument("--listen: '" + options.host + "' is not an IP address");

  std::unique_ptr<Server> server(new Server(ctx));
  std::vector<net::io_context*> iocs;
  for (const auto& ioc : server->iocs_) iocs.push_back(ioc.get());
  PM_ASSIGN_OR_RETURN(server->listener_, Listener::create(iocs, {address, options.port}, ctx));
  return server;
}

Server::~Server() { stop(); }

void Server::handle_signals() {
  signals_.emplace(*iocs_[0], SIGINT, SIGTERM);
  signals_->async_wait([this](boost::system::error_code ec, int signal) {
    if (ec) return;
    log_event(LogLevel::kInfo, "signal", "signal=" + std::to_string(signal));
    request_stop();
  });
}

void Server::start() {
  for (const auto& ioc : iocs_) work_.push_back(net::make_work_guard(*ioc));
  listener_->run();
  log_event(LogLevel::kInfo, "listening",
            "address=" + ctx_->options.host + " port=" + std::to_string(port()) +
                " threads=" + std::to_string(ctx_->options.threads) +
                " tls=" + (ctx_->tls ? "on" : "off"));
  for (const auto& ioc : iocs_) {
    threads_.emplace_back([ioc = ioc.get()] {
      // A handler that throws is a bug in one session: log it and keep serving the others.
      for (;;) {
        try {
          ioc->run();
          return;
        } catch (const std::exception& e) {
          log_event(LogLevel::kError, "handler_exception", "error=" + log_value(e.what()));
        }
      }
    });
  }
}

void Server::request_stop() {
  {
    std::lock_guard lock(mutex_);
    if (stop_requested_) return;
    stop_requested_ = true;
  }
  ctx_->stopping.store(true);
  if (listener_) listener_->stop();  // null when create() failed to listen
  if (signals_) {
    net::post(*iocs_[0], [this] {
      boost::system::error_code ec;
      signals_->cancel(ec);
    });
  }
  ctx_->store->cancel_waiters();
  ctx_->registry.shutdown_all();
  stop_requested_cv_.notify_all();
}

void Server::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopped_) return;
    stopped_ = true;
  }
  request_stop();
  if (!threads_.empty()) {
    const bool clean = ctx_->registry.wait_empty(ctx_->options.shutdown_grace);
    if (!clean) {
      log_event(LogLevel::kWarn, "shutdown_forced",
                "connections=" + std::to_string(ctx_->registry.connections()));
    }
  }
  work_.clear();
  for (const auto& ioc : iocs_) ioc->stop();
  for (std::thread& t : threads_) t.join();
  threads_.clear();
  log_event(LogLevel::kInfo, "stopped",
            "sessions_total=" + std::to_string(ctx_->metrics.sessions_total.load()) +
                " bytes_sent=" + std::to_string(ctx_->metrics.bytes_sent_total.load()));
}

void Server::wait() {
  {
    std::unique_lock lock(mutex_);
    stop_requested_cv_.wait(lock, [this] { return stop_requested_; });
  }
  stop();
}

}  // namespace pm
