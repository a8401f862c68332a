// Helpers of the server tests: .pm files built in code, an in-process server on an ephemeral
// loopback port, and small blocking Beast clients (WebSocket and HTTP) with socket timeouts so
// that a misbehaving server fails a test instead of hanging it.
#pragma once

#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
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

// A blocking WebSocket client over loopback.
class WsClient {
 public:
  explicit WsClient(uint16_t port, int timeout_seconds = 15) : port_(port), ws_(ioc_) {
    beast::error_code ec;
    ws_.next_layer().connect({net::ip::make_address("127.0.0.1"), port}, ec);
    connected_ = !ec;
    if (ec) connect_error_ = ec.message();
    if (connected_) set_socket_timeout(ws_.next_layer(), timeout_seconds);
    ws_.read_message_max(64u << 20);
  }

  // The Origin header of the upgrade, as a browser's page would send it ("": none).
  void set_origin(std::string origin) { origin_ = std::move(origin); }

  // Sends the upgrade; returns 101 or the refusal's HTTP status (0 on a socket error).
  int handshake(const std::string& target, const std::string& authorization = {},
                std::string* body = nullptr) {
    if (!connected_) {
      if (body) *body = "connect failed: " + connect_error_;
      return 0;
    }
    ws_.set_option(websocket::stream_base::decorator([authorization, origin = origin_](
                                                         websocket::request_type& r) {
      if (!authorization.empty()) r.set(beast::http::field::authorization, authorization);
      if (!origin.empty()) r.set(beast::http::field::origin, origin);
    }));
    // The async form, because only it hands back the response of a refused upgrade.
    websocket::response_type res;
    beast::error_code ec = net::error::timed_out;
    ws_.async_handshake(res, "127.0.0.1:" + std::to_string(port_), target,
                        [&ec](beast::error_code e) { ec = e; });
    ioc_.run_for(std::chrono::seconds(15));
    ioc_.restart();
    if (body) *body = res.body();
    if (ec && (res.result_int() == 101 || res.result_int() == 0)) {
      if (body) *body = "handshake failed: " + ec.message();
      return 0;
    }
    return int(res.result_int());
  }

  // Reads one message: true with binary() / text in `out`, false on close or error.
  bool read(std::string& out, bool* binary, StreamResult& r) {
    beast::flat_buffer buf;
    beast::error_code ec;
    ws_.read(buf, ec);
    if (ec == websocket::error::closed) {
      r.close_code = int(ws_.reason().code);
      return false;
    }
    if (ec) {
      r.error = ec.message();
      return false;
    }
    out = beast::buffers_to_string(buf.data());
    *binary = ws_.got_binary();
    return true;
  }

  // Reads until the server closes; `on_message` (may be empty) sees each message first and
  // returns false to stop reading (the client then just drops the connection).
  void read_all(StreamResult& r,
                const std::function<bool(WsClient&, bool binary, const std::string&)>& on_message = {}) {
    std::string msg;
    bool binary = false;
    while (read(msg, &binary, r)) {
      if (binary) {
        r.bytes.insert(r.bytes.end(), msg.begin(), msg.end());
        ++r.binary_frames;
        r.frame_sizes.push_back(msg.size());
      } else {
        json j = json::parse(msg, nullptr, false);
        if (j.is_object() && j.value("type", "") == "hello") r.hello = j;
        if (j.is_object() && j.value("type", "") == "end") r.end = j;
      }
      if (on_message && !on_message(*this, binary, msg)) return;
    }
  }

  void send_text(const std::string& text) {
    beast::error_code ec;
    ws_.text(true);
    ws_.write(net::buffer(text), ec);
  }
  void send_binary(const std::string& data) {
    beast::error_code ec;
    ws_.binary(true);
    ws_.write(net::buffer(data), ec);
  }
  // Drops the TCP connection without a close frame.
  void drop() {
    beast::error_code ec;
    ws_.next_layer().close(ec);
  }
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
inline StreamResult stream(uint16_t port, const std::string& target,
                           const std::string& authorization = {}) {
  StreamResult r;
  WsClient c(port);
  r.status = c.handshake(target, authorization, &r.refusal_body);
  if (r.status == 101) c.read_all(r);
  return r;
}

// A blocking HTTP request; status 0 on a socket error.
inline beast::http::response<beast::http::string_body> http_request(
    uint16_t port, const std::string& target,
    const std::vector<std::pair<beast::http::field, std::string>>& headers = {},
    beast::http::verb method = beast::http::verb::get) {
  net::io_context ioc;
  tcp::socket s(ioc);
  beast::error_code ec;
  beast::http::response<beast::http::string_body> res;
  s.connect({net::ip::make_address("127.0.0.1"), port}, ec);
  if (ec) return res;
  set_socket_timeout(s, 10);
  beast::http::request<beast::http::empty_body> req(method, target, 11);
  req.set(beast::http::field::host, "127.0.0.1");
  for (const auto& [f, v] : headers) req.set(f, v);
  beast::http::write(s, req, ec);
  if (ec) return res;
  beast::flat_buffer buf;
  beast::http::response_parser<beast::http::string_body> parser;
  parser.body_limit(256u << 20);
  if (method == beast::http::verb::head) parser.skip(true);
  beast::http::read(s, buf, parser, ec);
  if (ec) return res;
  return parser.release();
}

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
