#include "server_test_util.h"

namespace pm::test {

WsClient::WsClient(uint16_t port, int timeout_seconds) : port_(port), ws_(ioc_) {
  beast::error_code ec;
  ws_.next_layer().connect({net::ip::make_address("127.0.0.1"), port}, ec);
  connected_ = !ec;
  if (ec) connect_error_ = ec.message();
  if (connected_) set_socket_timeout(ws_.next_layer(), timeout_seconds);
  ws_.read_message_max(64u << 20);
}

WsClient::~WsClient() = default;

int WsClient::handshake(const std::string& target, const std::string& authorization,
                        std::string* body) {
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

bool WsClient::read(std::string& out, bool* binary, StreamResult& r) {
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

void WsClient::read_all(StreamResult& r,
                        const std::function<bool(WsClient&, bool, const std::string&)>& on_message) {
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

void WsClient::send_text(const std::string& text) {
  beast::error_code ec;
  ws_.text(true);
  ws_.write(net::buffer(text), ec);
}

void WsClient::send_binary(const std::string& data) {
  beast::error_code ec;
  ws_.binary(true);
  ws_.write(net::buffer(data), ec);
}

void WsClient::drop() {
  beast::error_code ec;
  ws_.next_layer().close(ec);
}

StreamResult stream(uint16_t port, const std::string& target, const std::string& authorization) {
  StreamResult r;
  WsClient c(port);
  r.status = c.handshake(target, authorization, &r.refusal_body);
  if (r.status == 101) c.read_all(r);
  return r;
}

beast::http::response<beast::http::string_body> http_request(
    uint16_t port, const std::string& target,
    const std::vector<std::pair<beast::http::field, std::string>>& headers,
    beast::http::verb method) {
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

}  // namespace pm::test
