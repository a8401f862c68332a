// Helpers of the server tests: .pm files built in code, an in-process server on an ephemeral
// loopback port, and small blocking Beast clients (WebSocket and HTTP) with socket timeouts so
// that a misbehaving server fails a test instead of hanging it.
#pragma once

#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/mesh.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "proto/pm_file.h"
#include "server/net/server.h"
#include "server/net/server_context.h"

namespace pm::test {

namespace beast = boost::beast;
namespace net = boost::asio;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using nlohmann::json;

// The .pm bytes of `mesh` (an oriented manifold), built with the fast builder options.
inline std::vector<uint8_t> make_pm_bytes(const Mesh& mesh, const EncodeOptions& encode = {},
                                          int bits = 12) {
  Result<Quantizer> q = fit_quantizer(mesh, bits);
  if (!q) return {};
  const QuantizedMesh qm = quantize(mesh, *q);
  Result<ProgressiveMesh> pm = build_progressive_mesh(qm, *q, fast_build_options());
  if (!pm) return {};
  Result<std::vector<uint8_t>> bytes = encode_pm_file(std::move(*pm), encode);
  return bytes ? std::move(*bytes) : std::vector<uint8_t>();
}

inline void write_file(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return;
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

// A fresh folder under the temp dir, removed at the end.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("pmstream-server-" + std::to_string(getpid()) + "-" + name)) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

// Options for a test server on 127.0.0.1, any port, quiet logs.
inline ServerOptions test_options(const std::string& models_dir) {
  ServerOptions o;
  o.models_dir = models_dir;
  o.host = "127.0.0.1";
  o.port = 0;
  o.threads = 2;
  o.log_level = LogLevel::kError;
  o.handshake_timeout = std::chrono::milliseconds(3000);
  o.idle_timeout = std::chrono::milliseconds(10000);
  // One chunk per frame: the protocol tests count frames (ws_frames_test.cpp runs the default).
  o.max_frame_bytes = 0;
  return o;
}

// A started in-process server.
inline std::unique_ptr<Server> start_server(const ServerOptions& options) {
  Result<std::unique_ptr<Server>> s = Server::create(options);
  if (!s) {
    ADD_FAILURE() << "server did not start: " << s.status().message();
    return nullptr;
  }
  (*s)->start();
  // The server listens while its loader validates the models; tests that list them want them
  // ready (tests/server/model_store_test.cpp covers requests during the load).
  (*s)->context().store->wait_until_loaded();
  return std::move(*s);
}

inline void set_socket_timeout(tcp::socket& s, int seconds) {
  timeval tv{seconds, 0};
  setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(s.native_handle(), SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
}

// What a whole stream session gave.
struct StreamResult {
  int status = 0;              // 101, or the HTTP status of a refusal
  std::string refusal_body;    // the body of a refusal
  std::vector<uint8_t> bytes;  // every binary payload, concatenated
  size_t binary_frames = 0;
  std::vector<size_t> frame_sizes;  // of each binary frame
  json hello;
  json end;
  int close_code = -1;  // -1: no close frame (the connection dropped, or a read error)
  std::string error;    // the read error, if not a close
};

// A blocking WebSocket client over loopback. Its members are defined in server_test_util.cpp:
// compiled once there, Beast's WebSocket and HTTP operations cost each test unit about 16 s
// less at -O3.
class WsClient {
 public:
  explicit WsClient(uint16_t port, int timeout_seconds = 15);
  ~WsClient();

  // The Origin header of the upgrade, as a browser's page would send it ("": none).
  void set_origin(std::string origin) { origin_ = std::move(origin); }

  // Sends the upgrade; returns 101 or the refusal's HTTP status (0 on a socket error).
  int handshake(const std::string& target, const std::string& authorization = {},
                std::string* body = nullptr);

  // Reads one message: true with binary() / text in `out`, false on close or error.
  bool read(std::string& out, bool* binary, StreamResult& r);

  // Reads until the server closes; `on_message` (may be empty) sees each message first and
  // returns false to stop reading (the client then just drops the connection).
  void read_all(StreamResult& r,
                const std::function<bool(WsClient&, bool binary, const std::string&)>& on_message = {});

  void send_text(const std::string& text);
  void send_binary(const std::string& data);
  // Drops the TCP connection without a close frame.
  void drop();
  websocket::stream<tcp::socket>& ws() { return ws_; }

 private:
  uint16_t port_;
  net::io_context ioc_;
  websocket::stream<tcp::socket> ws_;
  bool connected_ = false;
  std::string connect_error_;
  std::string origin_;
};

// One whole stream of `target`.
StreamResult stream(uint16_t port, const std::string& target, const std::string& authorization = {});

// A blocking HTTP request; status 0 on a socket error.
beast::http::response<beast::http::string_body> http_request(
    uint16_t port, const std::string& target,
    const std::vector<std::pair<beast::http::field, std::string>>& headers = {},
    beast::http::verb method = beast::http::verb::get);

// True once `pred` holds, polling for up to `seconds`.
template <class Pred>
bool eventually(Pred pred, double seconds = 5) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

}  // namespace pm::test
