// A connection from accept to upgrade: detects TLS (when the server has a certificate),
// reads HTTP requests under the handshake timeout and the header/body caps, answers the
// routes of http_routes.h, and hands a valid WebSocket upgrade to ws_session.h. Refusals of
// an upgrade (400 401 404 409 416 503) are plain HTTP responses, as PROTOCOL.md 6.1 says.
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <chrono>
#include <memory>

#include "server/net/server_context.h"
#include "server/net/session_stream.h"

namespace pm {

// Starts serving an accepted socket (whose executor is the connection's strand) from `peer`.
void start_connection(SessionSocket socket, const boost::asio::ip::tcp::endpoint& peer,
                      std::shared_ptr<ServerContext> ctx,
                      std::chrono::steady_clock::time_point accepted);

}  // namespace pm
