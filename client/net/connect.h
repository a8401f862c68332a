// What the network client's two transports (WebSocket streams, stream_session_impl.h, and
// file downloads, http_fetch.cpp) share to reach a server: the TCP connection to a URL's host,
// and the name checks of a TLS client.
#pragma once

#include <openssl/ssl.h>

#include <string>
#include <utility>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>

#include "client/net/url.h"

namespace pm::net {

// Connects `tcp` to url.host:url.port, then calls done(error_code, resolved): at once for a
// numeric address (a resolver costs a thread per io_context), else after `resolver` resolved
// the name (resolved false: the name did not resolve, and the error says why).
template <class Done>
void async_connect_to(const StreamUrl& url, boost::asio::ip::tcp::resolver& resolver,
                      boost::beast::tcp_stream& tcp, Done done) {
  using tcp_t = boost::asio::ip::tcp;
  boost::beast::error_code ec;
  const boost::asio::ip::address address = boost::asio::ip::make_address(url.host, ec);
  if (!ec) {
    tcp.async_connect(tcp_t::endpoint(address, url.port),
                      [done = std::move(done)](boost::beast::error_code e) mutable { done(e, true); });
    return;
  }
  resolver.async_resolve(url.host, std::to_string(url.port),
                         [&tcp, done = std::move(done)](boost::beast::error_code e,
                                                        tcp_t::resolver::results_type results) mutable {
                           if (e) return done(e, false);
                           tcp.async_connect(results, [done = std::move(done)](boost::beast::error_code c,
                                                                               const tcp_t::endpoint&) mutable {
                             done(c, true);
                           });
                         });
}

// SNI, and the name the server's certificate must carry; false if the name cannot be set.
inline bool prepare_tls_client(boost::beast::ssl_stream<boost::beast::tcp_stream>& stream, const std::string& host) {
  if (!SSL_set_tlsext_host_name(stream.native_handle(), host.c_str())) return false;
  stream.set_verify_callback(boost::asio::ssl::host_name_verification(host));
  return true;
}

}  // namespace pm::net
