// The streaming session over TLS (stream_session_impl.h).
#include "client/net/stream_session_impl.h"

namespace pm::net::session_detail {

void start_tls_session(boost::asio::io_context& ioc, boost::asio::ssl::context* tls,
                       const StreamRequest& request, const SessionOptions& options,
                       StreamObserver* observer, StreamDone done) {
  std::make_shared<Session<true>>(ioc, tls, request, options, observer, std::move(done))->start();
}

}  // namespace pm::net::session_detail
