#include "client/net/stream_session.h"

#include <algorithm>

#include <boost/asio/ssl/context.hpp>

namespace pm::net {

size_t discard_read_bytes_for(uint32_t sessions) {
  constexpr size_t kLargest = 256 * 1024, kSmallest = 64 * 1024, kAll = 32u << 20;
  const size_t share = kAll / std::max<uint32_t>(sessions, 1) / 4096 * 4096;  // whole pages
  return std::clamp(share, kSmallest, kLargest);
}

void set_failure(StreamResult* result, const std::string& kind, const std::string& message) {
  result->status = kind == "version"   ? Status::unsupported(message)
                   : kind == "corrupt" ? Status::corrupt(message)
                                       : Status::io_error(message);
  result->error_kind = kind;
  result->complete = false;
}

void start_stream_session(boost::asio::io_context& ioc, boost::asio::ssl::context* tls,
                          const StreamRequest& request, const SessionOptions& options,
                          StreamObserver* observer, StreamDone done) {
  if (request.url.tls) {
    if (tls == nullptr) {
      StreamResult r;
      r.status = Status::invalid_argument("wss:// needs a TLS context");
      r.error_kind = "tls";
      done(r, nullptr);
      return;
    }
    session_detail::start_tls_session(ioc, tls, request, options, observer, std::move(done));
  } else {
    session_detail::start_tcp_session(ioc, request, options, observer, std::move(done));
  }
}

Result<std::shared_ptr<boost::asio::ssl::context>> make_tls_context(bool insecure,
                                                                    const std::string& ca_file) {
  auto ctx = std::make_shared<boost::asio::ssl::context>(boost::asio::ssl::context::tls_client);
  boost::system::error_code ec;
  if (insecure) {
    ctx->set_verify_mode(boost::asio::ssl::verify_none, ec);
    return ctx;
  }
  if (!ca_file.empty()) {
    ctx->load_verify_file(ca_file, ec);
    if (ec) return Status::io_error(ca_file + ": cannot load CA certificates: " + ec.message());
  } else {
    ctx->set_default_verify_paths(ec);
    if (ec) return Status::io_error("cannot load the system's CA certificates: " + ec.message());
  }
  ctx->set_verify_mode(boost::asio::ssl::verify_peer, ec);
  return ctx;
}

}  // namespace pm::net
