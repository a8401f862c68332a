// A WebSocket stream session (proto/PROTOCOL.md section 6): hello, the model's chunks as
// binary frames straight from the shared model buffer, end, close. One write in flight at a
// time and the next chunk only after it completed, so a slow reader costs no buffer of ours;
// control messages (pause, resume, rate, limit, stop) are read meanwhile. With keep_open=1 the
// connection stays open after end and a `stream` message starts the model again (PROTOCOL.md
// 6.7). All handlers run on the connection's strand.
#pragma once

#include <boost/beast/ssl/ssl_stream.hpp>
#include <chrono>
#include <memory>
#include <string>

#include "server/net/http_routes.h"
#include "server/net/model.h"
#include "server/net/server_context.h"
#include "server/net/session_registry.h"
#include "server/net/session_stream.h"
#include "server/net/stream_query.h"

namespace pm {

// Everything the HTTP session checked before the upgrade.
struct UpgradedStream {
  std::shared_ptr<const Model> model;
  StreamQuery query;
  StreamSlot slot;   // the stream's place under the session caps
  std::string peer;  // "address:port", for logs
  std::chrono::steady_clock::time_point accepted;  // TCP accept, for the handshake latency
};

// Takes over the connection and answers the upgrade request `req` (already validated).
void start_ws_session(SessionStream stream, HttpRequest req, UpgradedStream request,
                      std::shared_ptr<ServerContext> ctx);
void start_ws_session(boost::beast::ssl_stream<SessionStream> stream, HttpRequest req,
                      UpgradedStream request, std::shared_ptr<ServerContext> ctx);

}  // namespace pm
