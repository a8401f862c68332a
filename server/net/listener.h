// Accepts TCP connections and gives each its own strand (Beast's advanced server layout).
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <memory>

#include "common/status.h"
#include "server/net/server_context.h"

namespace pm {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // Opens, binds and listens (so the port is known before run()). Fails naming the address.
  static Result<std::shared_ptr<Listener>> create(boost::asio::io_context& ioc,
                                                  const boost::asio::ip::tcp::endpoint& endpoint,
                                                  std::shared_ptr<ServerContext> ctx);
  uint16_t port() const { return port_; }
  void run();   // starts accepting
  void stop();  // closes the acceptor (from any thread)

 private:
  Listener(boost::asio::io_context& ioc, std::shared_ptr<ServerContext> ctx);
  void do_accept();
  void on_accept(boost::system::error_code ec, boost::asio::ip::tcp::socket socket);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer retry_;
  std::shared_ptr<ServerContext> ctx_;
  uint16_t port_ = 0;
};

}  // namespace pm
