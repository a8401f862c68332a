// https and wss with a self-signed certificate made by the openssl command at test time.
#include <gtest/gtest.h>

#include <boost/asio/ssl.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cstdlib>

#include "server_fixture.h"

namespace pm {
namespace {

using test::ServerModels;
namespace ssl = boost::asio::ssl;
namespace bhttp = boost::beast::http;

class TlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::system("command -v openssl > /dev/null 2>&1") != 0) {
      GTEST_SKIP() << "the openssl command is not installed";
    }
    dir_ = std::make_unique<test::TempDir>("tls");
    cert_ = (dir_->path() / "cert.pem").string();
    key_ = (dir_->path() / "key.pem").string();
    const std::string cmd =
        "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 "
        "-subj /CN=localhost -keyout '" + key_ + "' -out '" + cert_ + "' > /dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    ServerOptions o = test::test_options(ServerModels::get().dir());
    o.tls_cert = cert_;
    o.tls_key = key_;
    server_ = test::start_server(o);
    ASSERT_TRUE(server_);
    client_ctx_.load_verify_file(cert_);
    client_ctx_.set_verify_mode(ssl::verify_peer);
  }

  std::unique_ptr<test::TempDir> dir_;
  std::string cert_, key_;
  std::unique_ptr<Server> server_;
  ssl::context client_ctx_{ssl::context::tls_client};
};

TEST_F(TlsTest, WssStreamIsTheFile) {
  test::net::io_context ioc;
  test::websocket::stream<test::beast::ssl_stream<test::tcp::socket>> ws(ioc, client_ctx_);
  test::beast::get_lowest_layer(ws).connect({test::net::ip::make_address("127.0.0.1"), server_->port()});
  test::set_socket_timeout(test::beast::get_lowest_layer(ws), 10);
  ws.next_layer().handshake(ssl::stream_base::client);  // verifies the certificate
  ws.handshake("localhost", "/v1/stream/bunny");
  std::vector<uint8_t> bytes;
  test::beast::error_code ec;
  bool got_end = false;
  for (;;) {
    test::beast::flat_buffer buf;
    ws.read(buf, ec);
    if (ec) break;
    const std::string msg = test::beast::buffers_to_string(buf.data());
    if (ws.got_binary()) {
      bytes.insert(bytes.end(), msg.begin(), msg.end());
    } else {
      got_end = got_end || msg.find("\"end\"") != std::string::npos;
    }
  }
  EXPECT_EQ(ec, test::websocket::error::closed);
  EXPECT_EQ(ws.reason().code, 1000);
  EXPECT_TRUE(got_end);
  EXPECT_EQ(bytes, ServerModels::get()["bunny"].bytes);
}

TEST_F(TlsTest, HttpsAndPlainOnTheSamePort) {
  test::net::io_context ioc;
  test::beast::ssl_stream<test::tcp::socket> s(ioc, client_ctx_);
  test::beast::get_lowest_layer(s).connect({test::net::ip::make_address("127.0.0.1"), server_->port()});
  test::set_socket_timeout(test::beast::get_lowest_layer(s), 10);
  s.handshake(ssl::stream_base::client);
  bhttp::request<bhttp::empty_body> req(bhttp::verb::get, "/v1/models/cube.pm", 11);
  req.set(bhttp::field::host, "localhost");
  bhttp::write(s, req);
  test::beast::flat_buffer buf;
  bhttp::response<bhttp::string_body> res;
  bhttp::read(s, buf, res);
  EXPECT_EQ(res.result_int(), 200);
  const std::vector<uint8_t>& file = ServerModels::get()["cube"].bytes;
  EXPECT_EQ(res.body(), std::string(file.begin(), file.end()));
  // Plain HTTP is still served next to TLS (detected per connection).
  EXPECT_EQ(test::http_request(server_->port(), "/healthz").result_int(), 200);
}

TEST_F(TlsTest, GarbageHandshakeEndsOnlyThatConnection) {
  test::net::io_context ioc;
  test::tcp::socket s(ioc);
  s.connect({test::net::ip::make_address("127.0.0.1"), server_->port()});
  test::set_socket_timeout(s, 5);
  // A TLS record header followed by junk.
  const unsigned char junk[] = {0x16, 0x03, 0x01, 0x00, 0x10, 1, 2, 3, 4, 5, 6, 7, 8,
                                9,    10,   11,   12,   13,   14, 15, 16};
  test::net::write(s, test::net::buffer(junk, sizeof junk));
  char buf[256];
  test::beast::error_code ec;
  for (int i = 0; i < 100 && !ec; ++i) s.read_some(test::net::buffer(buf), ec);  // an alert, then EOF
  EXPECT_TRUE(ec == test::net::error::eof || ec == test::net::error::connection_reset) << ec.message();
  EXPECT_EQ(test::http_request(server_->port(), "/healthz").result_int(), 200);
}

TEST(TlsConfigTest, MissingCertificateIsAStartupError) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.tls_cert = "/nonexistent/cert.pem";
  o.tls_key = "/nonexistent/key.pem";
  Result<std::unique_ptr<Server>> s = Server::create(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.status().message().find("/nonexistent/cert.pem"), std::string::npos);
}

}  // namespace
}  // namespace pm
