// The command line of pmstream-server.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "server/net/log.h"
#include "server/net/origin_policy.h"

namespace pm {

enum class SendfileMode { kOff, kOn, kAuto };

struct Model;

struct ServerOptions {
  std::string models_dir;  // the .pm files (and mesh files to build) that are served
  std::string cache_dir;   // where built .pm files go; empty: <models_dir>/.pmcache
  // Where the models' bytes are held for sendfile (model_bytes.h): unlinked files in this
  // folder; empty: the cache folder if it exists, else the models folder; "off": memfds only.
  std::string spool_dir;
  std::string host = "0.0.0.0";
  uint16_t port = 8080;   // 0: any free port (Server::port() says which)
  unsigned threads = 0;   // io_context threads; 0: hardware threads
  std::string tls_cert;   // PEM certificate chain; with tls_key, serves https and wss
  std::string tls_key;    // PEM private key
  std::string token;      // when set, /v1/ requests need "Authorization: Bearer <token>"
  std::string web_dir;    // the viewer's files (web_files.h), served at /web/; empty: none
  OriginPolicy allowed_origins;  // web pages that may use the server (--allow-origin)
  uint32_t max_sessions = 10000;      // WebSocket streams at once (503 beyond)
  uint32_t max_sessions_per_ip = 0;   // per client address; 0: no cap of its own
  uint64_t rate_limit = 0;            // bytes/s cap per stream; 0: none
  uint32_t send_buffer = 0;           // SO_SNDBUF of each connection; 0: the system's
  // Whole chunks per WebSocket frame up to this many bytes (stream_cursor.h: frame_budget);
  // 0: one chunk per frame.
  uint32_t max_frame_bytes = 256000;
  // Besides doubling with the bytes sent, a frame may grow to what the connection delivers in
  // this time (TCP's delivery-rate estimate); 0: doubling only. Behind a proxy the estimate is
  // the proxy's link, not the client's, so a proxied server should set 0.
  std::chrono::microseconds frame_time{4000};
  // Plain-TCP streams may send the model's bytes with sendfile(2) from their file
  // (zero_copy_stream.h) instead of copying them into each socket. kAuto: always from a spool
  // file (model_bytes.h), whose large folios sendfile moves cheaply; from a memfd only while at
  // least sendfile_sessions streams are open, when the copies in flight no longer fit in the
  // caches and every reader copying from the same shared pages wins (bench/RESULTS.md); with
  // fewer, the copy costs less than sendfile's references to its 4 KiB pages.
  SendfileMode sendfile = SendfileMode::kAuto;
  uint32_t sendfile_sessions = 256;
  // Bytes of models rewritten for clients of older formats kept for later streams
  // (ModelStore::Options::rewrite_cache_bytes).
  uint64_t rewrite_cache_bytes = uint64_t(1) << 30;
  std::chrono::milliseconds handshake_timeout{10000};  // HTTP request, TLS and WS handshakes
  std::chrono::milliseconds idle_timeout{60000};       // WebSocket session with no traffic
  std::chrono::milliseconds shutdown_grace{3000};      // stop(): wait this long for closes
  LogLevel log_level = LogLevel::kInfo;
  bool help = false;  // --help: print server_usage() and exit 0
  // Tests only (no option sets it): how a .pm file becomes a Model, as ModelStore::Options::load
  // (to hold a load back); empty: the store's own.
  std::function<Result<std::shared_ptr<const Model>>(const std::string& id, const std::string& path)>
      load_model;
};

// Parses the arguments after the program name. A usage error (unknown option, missing or bad
// value, no --models, only one of --tls-cert/--tls-key) is kInvalidArgument with a one-line
// message such as "--threads must be an integer in 1..1024 (got 'x')".
Result<ServerOptions> parse_server_args(const std::vector<std::string>& args);

// The --help text.
std::string server_usage();

}  // namespace pm
