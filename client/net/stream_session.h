// One streaming session of the network client (PROTOCOL.md section 6): connect over TCP or
// TLS, open the WebSocket with the query parameters and token, read the hello, feed every
// binary payload to a StreamReceiver (or, with decode off, only follow the chunk framing),
// and after a dropped connection resume from the last complete batch on a new connection
// (from_batch + checksum), keeping the decoder state. Many sessions run at once on one
// io_context, each on its own strand; a session costs a socket, a read buffer and its mesh,
// never a thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ssl/context.hpp>

#include "client/net/server_messages.h"
#include "client/net/stream_receiver.h"
#include "client/net/url.h"
#include "common/status.h"
#include "proto/pm_format.h"

namespace pm::net {

// What to ask the server for (the query parameters of PROTOCOL.md 6.1).
struct StreamRequest {
  StreamUrl url;
  std::string token;                 // sent as "Authorization: Bearer ..." when not empty
  std::optional<uint64_t> max_faces;
  std::optional<double> max_error;   // model units
  std::optional<uint64_t> max_bytes; // over the whole stream, across resumes
  uint64_t rate = 0;                 // bytes/s, 0: no cap asked
  // Sent as format=1.M: the newest format to send. This decoder's by default, so that a newer
  // server sends nothing it cannot read; older ones ask the server to rewrite the model.
  uint16_t format_minor = kPmVersionMinor;
};

struct SessionOptions {
  bool decode = true;         // false: receive and count chunks only (load --discard)
  bool keep_vsplits = false;  // keep the PM in the receiver (fetch cuts LODs from it)
  // Probability that this stream closes its TCP connection once, at a random byte, and
  // resumes on a new connection (load --drop).
  double drop_probability = 0;
  uint64_t seed = 0;  // for the drop point
  // Discard mode: the most bytes one read takes (discard_read_bytes_for sizes it for load).
  size_t discard_read_bytes = 64 * 1024;
  // Reconnections in a row that bring no new byte before the session gives up.
  uint32_t max_reconnects = 5;
  std::chrono::milliseconds handshake_timeout{10000};  // TCP connect and TLS handshake
  // From the request to the server's answer (the WebSocket upgrade, or a download's response
  // header). Longer: a server may hold the answer until the model is ready (pmstream-server
  // loads or builds it first, PROTOCOL.md 6.1), and a client that gave up and asked again
  // would only queue behind its own request.
  std::chrono::milliseconds response_timeout{600000};
  std::chrono::milliseconds idle_timeout{30000};       // no byte (pings go out at half of it)
  // Set: the WebSocket is opened with keep_open=1 (PROTOCOL.md 6.7) and, after each stream
  // that the server ended with its end message, `again` is asked whether to stream the model
  // once more on the same connection (a `stream` message with the request's limits and rate);
  // `done` is then called once per stream. When it says no, the client closes the WebSocket
  // with 1000. Unset: one stream, and the server closes after its end.
  std::function<bool()> again;
};

// The discard reads of `sessions` concurrent sessions: up to 256 kB, so that a large frame
// takes one or two reads, and with many sessions whole pages of a 32 MB share (at least 64 kB
// each), so that the buffers the kernel copies into stay in cache.
size_t discard_read_bytes_for(uint32_t sessions);

// How a stream ended. Times are seconds since start(), or -1 if never reached.
struct StreamResult {
  Status status;           // ok if the stream ended as the server meant it (complete or limit)
  std::string error_kind;  // "" if ok; else e.g. "http_404", "corrupt", "dropped", "timeout"
  int http_status = 0;     // the refusal's status code, if the server refused the upgrade
  bool complete = false;   // DONE received (and, when decoding, the checksum verified)
  std::string end_reason;  // from the server's "end" message ("" if none arrived)
  ServerHello hello;       // the first connection's
  uint64_t bytes = 0;      // binary payload bytes received, all connections
  uint32_t connections = 0;  // opened for this stream (0: it ran on the previous one's)
  // keep_open: the stream ended with `end` and its WebSocket is still open, so the session goes
  // on with `again` instead of ending.
  bool reusable = false;
  uint32_t resumes = 0;       // new connections that continued the stream (from_batch)
  uint32_t forced_drops = 0;  // connections closed on purpose (drop_probability)
  uint32_t redirects = 0;     // HTTP redirects followed (a .pm download)
  uint32_t batches = 0;       // VSPL chunks received
  uint32_t vsplits = 0;       // splits applied (decode mode)
  uint32_t vsplit_count = 0;  // in the header (decode mode)
  double t_hello = -1, t_first_byte = -1, t_base = -1, t_end = -1;
};

// Progress callbacks for one session, called on its strand. `receiver` is null when the
// session does not decode.
class StreamObserver {
 public:
  virtual ~StreamObserver() = default;
  virtual void on_hello(const ServerHello& /*hello*/) {}
  virtual void on_payload(const StreamReceiver* /*receiver*/, const PayloadEffect& /*effect*/,
                          uint64_t /*bytes*/) {}
};

using StreamDone = std::function<void(const StreamResult& result, const StreamReceiver* receiver)>;

// Marks a stream failed with an error of `kind` (also its error_kind): "version" is
// kUnsupported, "corrupt" kCorrupt, any other kind (a transport's) kIoError.
void set_failure(StreamResult* result, const std::string& kind, const std::string& message);

// Starts one stream on `ioc`. `tls` must be set for a wss:// URL and outlive the session; the
// observer (may be null) too. `done` is called once, on the session's strand, with the result
// and the receiver (null when not decoding; valid only during the call).
void start_stream_session(boost::asio::io_context& ioc, boost::asio::ssl::context* tls,
                          const StreamRequest& request, const SessionOptions& options,
                          StreamObserver* observer, StreamDone done);

// Internal: start_stream_session for each transport, one translation unit each
// (stream_session_tcp.cpp, stream_session_tls.cpp: the Beast stack is instantiated once per
// transport, and the two compile in parallel).
namespace session_detail {
void start_tcp_session(boost::asio::io_context& ioc, const StreamRequest& request,
                       const SessionOptions& options, StreamObserver* observer, StreamDone done);
void start_tls_session(boost::asio::io_context& ioc, boost::asio::ssl::context* tls,
                       const StreamRequest& request, const SessionOptions& options,
                       StreamObserver* observer, StreamDone done);
}  // namespace session_detail

// A TLS client context: the system's trusted roots (or `ca_file` when not empty) and peer
// verification, or no verification at all when `insecure` (self-signed test servers).
Result<std::shared_ptr<boost::asio::ssl::context>> make_tls_context(bool insecure,
                                                                    const std::string& ca_file);

}  // namespace pm::net
