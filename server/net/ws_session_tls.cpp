// start_ws_session over TLS.
#include "server/net/ws_session_impl.h"

namespace pm {

using namespace ws_detail;

void start_ws_session(beast::ssl_stream<SessionStream> stream, HttpRequest req,
                      UpgradedStream request, std::shared_ptr<ServerContext> ctx) {
  std::make_shared<WsSession<beast::ssl_stream<SessionStream>>>(
      std::move(stream), std::move(req), std::move(request), std::move(ctx))
      ->run();
}

}  // namespace pm
