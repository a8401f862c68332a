// Accepts TCP connections and gives each its own strand (Beast's advanced server layout), on
// the I/O threads' io_contexts in turn.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <memory>
#include <vector>

#include "common/status.h"
#include "server/net/server_context.h"
#include "server/net/session_stream.h"

namespace pm {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // Opens, binds and listens (so the port is known before run()). Fails naming the address.
  // `iocs`: one per I/O thread, at least one; the acceptor runs on the first.
  static Result<std::shared_ptr<Listener>> create(std::vector<boost::asio::io_context*> iocs,
                                                  const boost::asio::ip::tcp::endpoint& endpoint,
                                                  std::shared_ptr<ServerContext> ctx);
  uint16_t port() const { return port_; }
  void run();   // starts accepting
  void stop();  // closes the acceptor (from any thread)

 private:
  Listener(std::vector<boost::asio::io_context*> iocs, std::shared_ptr<ServerContext> ctx);
  void do_accept();
  void on_accept(boost::system::error_code ec, SessionSocket socket);

  boost::asio::ip::tcp::endpoint peer_;  // filled by accept() (only the acceptor's strand uses it)

  std::vector<boost::asio::io_context*> iocs_;
  size_t next_ioc_ = 0;  // where the next connection goes (only the acceptor's strand uses it)
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer retry_;
  std::shared_ptr<ServerContext> ctx_;
  uint16_t port_ = 0;
};

}  // namespace pm
