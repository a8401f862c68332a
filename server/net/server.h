// pmstream-server in process: N I/O threads, each running an io_context of its own (a
// connection stays on the one it was accepted onto, as with nginx's workers: no handler of a
// connection wakes another thread), the listener, the models, and a graceful stop (stop
// accepting, close every stream with 1001, wait a little, end).
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "common/status.h"
#include "server/net/listener.h"
#include "server/net/server_args.h"
#include "server/net/server_context.h"

namespace pm {

class Server {
 public:
  // Loads the models, sets up TLS and binds the listening socket (port 0: any free port, see
  // port()). Fails with a message naming what (folder, certificate, address) is wrong.
  static Result<std::unique_ptr<Server>> create(const ServerOptions& options);
  ~Server();  // stop()

  uint16_t port() const { return listener_->port(); }
  ServerContext& context() { return *ctx_; }
  const Metrics& metrics() const { return ctx_->metrics; }

  // Starts the I/O threads and accepting.
  void start();
  // Makes SIGINT and SIGTERM call request_stop(). Call before start().
  void handle_signals();
  // Asks for a stop from any thread (also from an I/O handler); returns at once.
  void request_stop();
  // Graceful stop: stops accepting, closes every stream with 1001, waits until every
  // connection has gone or options.shutdown_grace passed, then ends the I/O threads. Returns
  // when they are joined. Idempotent.
  void stop();
  // Blocks until request_stop() (or a signal), then stop()s.
  void wait();

 private:
  explicit Server(std::shared_ptr<ServerContext> ctx);

  std::shared_ptr<ServerContext> ctx_;  // declared first: sessions still in iocs_ use it
  std::vector<std::unique_ptr<boost::asio::io_context>> iocs_;  // one per I/O thread
  std::vector<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work_;
  std::shared_ptr<Listener> listener_;
  std::optional<boost::asio::signal_set> signals_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable stop_requested_cv_;
  bool stop_requested_ = false;
  bool stopped_ = false;
};

}  // namespace pm
