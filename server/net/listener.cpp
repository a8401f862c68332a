#include "server/net/listener.h"

#include <boost/asio/strand.hpp>
#include <chrono>

#include "server/net/http_session.h"
#include "server/net/log.h"

namespace pm {

namespace net = boost::asio;
using tcp = net::ip::tcp;

Listener::Listener(std::vector<net::io_context*> iocs, std::shared_ptr<ServerContext> ctx)
    : iocs_(std::move(iocs)), acceptor_(net::make_strand(*iocs_.front())),
      retry_(acceptor_.get_executor()), ctx_(std::move(ctx)) {}

Result<std::shared_ptr<Listener>> Listener::create(std::vector<net::io_context*> iocs,
                                                   const tcp::endpoint& endpoint,
                                                   std::shared_ptr<ServerContext> ctx) {
  std::shared_ptr<Listener> l(new Listener(std::move(iocs), std::move(ctx)));
  boost::system::error_code ec;
  const std::string where = endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
  const auto failed = [&](const char* what) {
    return Status::io_error("cannot " + std::string(what) + " " + where + ": " + ec.message());
  };
  l->acceptor_.open(endpoint.protocol(), ec);
  if (ec) return failed("open a socket for");
  l->acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (ec) return failed("configure");
  l->acceptor_.bind(endpoint, ec);
  if (ec) return failed("bind");
  l->acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec) return failed("listen on");
  l->port_ = l->acceptor_.local_endpoint(ec).port();
  if (ec) return failed("read the port of");
  return l;
}

void Listener::run() {
  net::dispatch(acceptor_.get_executor(), [self = shared_from_this()] { self->do_accept(); });
}

void Listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);
    self->retry_.cancel();
  });
}

void Listener::do_accept() {
  if (!acceptor_.is_open()) return;
  // Each connection gets a strand of its own (its handlers never run concurrently), on the
  // I/O threads' io_contexts in turn.
  net::io_context& ioc = *iocs_[next_ioc_];
  next_ioc_ = (next_ioc_ + 1) % iocs_.size();
  acceptor_.async_accept(net::make_strand(ioc), peer_,
                         [self = shared_from_this()](boost::system::error_code ec, SessionSocket s) {
                           self->on_accept(ec, std::move(s));
                         });
}

void Listener::on_accept(boost::system::error_code ec, SessionSocket socket) {
  if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
  if (ec) {
    // Out of file descriptors, or the like: wait a little instead of spinning.
    ctx_->metrics.count_error(ErrorKind::kIo);
    log_event(LogLevel::kWarn, "accept_failed", "error=" + log_value(ec.message()));
    retry_.expires_after(std::chrono::milliseconds(50));
    retry_.async_wait([self = shared_from_this()](boost::system::error_code e) {
      if (!e) self->do_accept();
    });
    return;
  }
  start_connection(std::move(socket), peer_, ctx_, std::chrono::steady_clock::now());
  do_accept();
}

}  // namespace pm
