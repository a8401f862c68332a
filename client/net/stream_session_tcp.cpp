// The streaming session over plain TCP (stream_session_impl.h).
#include "client/net/stream_session_impl.h"

namespace pm::net::session_detail {

void start_tcp_session(boost::asio::io_context& ioc, const StreamRequest& request,
                       const SessionOptions& options, StreamObserver* observer, StreamDone done) {
  std::make_shared<Session<false>>(ioc, nullptr, request, options, observer, std::move(done))
      ->start();
}

}  // namespace pm::net::session_detail
