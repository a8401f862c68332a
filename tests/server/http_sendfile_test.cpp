// The .pm route over plain HTTP writes the model's bytes by sendfile(2) from its file
// (server/net/zero_copy_stream.h), ranges included, and a reader that stalls such a body is
// closed after the write's timeout like any other.
#include <gtest/gtest.h>

#include <thread>

#include "server_fixture.h"

namespace pm {
namespace {

using test::ServerModels;
namespace bhttp = boost::beast::http;

uint64_t sendfile_bytes(const Server& s) { return s.metrics().sendfile_bytes_total.load(); }

TEST(HttpSendfileTest, PmBodiesAndRangesGoBySendfileOnAKeptOpenConnection) {
  const std::vector<uint8_t>& bytes = ServerModels::get()["bunny"].bytes;
  const std::string file(bytes.begin(), bytes.end());
  for (SendfileMode mode : {SendfileMode::kOn, SendfileMode::kOff}) {
    ServerOptions o = test::test_options(ServerModels::get().dir());
    o.sendfile = mode;
    std::unique_ptr<Server> server = test::start_server(o);
    ASSERT_TRUE(server);
    test::net::io_context ioc;
    test::tcp::socket s(ioc);
    s.connect({test::net::ip::make_address("127.0.0.1"), server->port()});
    test::set_socket_timeout(s, 10);
    test::beast::flat_buffer buf;
    struct Case {
      const char* range;  // empty: the whole file
      bhttp::verb verb;
      std::string body;
    };
    const Case cases[] = {{"", bhttp::verb::get, file},
                          {"bytes=100-4099", bhttp::verb::get, file.substr(100, 4000)},
                          {"", bhttp::verb::head, ""},
                          {"bytes=-12", bhttp::verb::get, file.substr(file.size() - 12)},
                          {"", bhttp::verb::get, file}};
    uint64_t body_bytes = 0;
    for (const Case& c : cases) {
      bhttp::request<bhttp::empty_body> req(c.verb, "/v1/models/bunny.pm", 11);
      req.set(bhttp::field::host, "x");
      if (*c.range) req.set(bhttp::field::range, c.range);
      bhttp::write(s, req);
      bhttp::response_parser<bhttp::string_body> parser;
      parser.body_limit(64 << 20);
      if (c.verb == bhttp::verb::head) parser.skip(true);
      bhttp::read(s, buf, parser);
      EXPECT_EQ(parser.get().result_int(), *c.range ? 206 : 200) << c.range;
      EXPECT_EQ(parser.get().body(), c.body) << c.range;
      body_bytes += c.body.size();
    }
    // The server counts a sendfile once it returned, which may be after the client has read
    // its bytes.
    const uint64_t expected = mode == SendfileMode::kOn ? body_bytes : 0u;
    EXPECT_TRUE(test::eventually([&] { return sendfile_bytes(*server) == expected; }, 2))
        << sendfile_bytes(*server) << " bytes by sendfile, " << expected << " expected";
  }
}

TEST(HttpSendfileTest, AStalledReaderOfABodyIsClosedAfterTheTimeout) {
  const std::vector<uint8_t>& bytes = ServerModels::get()["sphere"].bytes;
  ASSERT_LT(bytes.size(), size_t(1) << 16);  // the timeout grows a second per 16 KiB
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.sendfile = SendfileMode::kOn;
  o.send_buffer = 4096;  // small kernel buffers: sendfile meets a full socket and must wait
  o.idle_timeout = std::chrono::milliseconds(200);
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  test::net::io_context ioc;
  test::tcp::socket s(ioc);
  s.open(test::tcp::v4());
  s.set_option(test::net::socket_base::receive_buffer_size(2048));
  s.connect({test::net::ip::make_address("127.0.0.1"), server->port()});
  test::set_socket_timeout(s, 10);
  bhttp::request<bhttp::empty_body> req(bhttp::verb::get, "/v1/models/sphere.pm", 11);
  req.set(bhttp::field::host, "x");
  bhttp::write(s, req);
  const uint64_t idle_before = server->metrics().errors[size_t(ErrorKind::kIdleTimeout)].load();
  // Not reading: the server's write waits for a writable socket until its timer closes it.
  EXPECT_TRUE(test::eventually([&] {
    return server->metrics().errors[size_t(ErrorKind::kIdleTimeout)].load() > idle_before;
  }, 8));
  EXPECT_GT(sendfile_bytes(*server), 0u);
  EXPECT_LT(sendfile_bytes(*server), bytes.size());  // it did stall
  // What was sent arrives, then the end of the connection, short of the body.
  test::beast::flat_buffer buf;
  bhttp::response_parser<bhttp::string_body> parser;
  test::beast::error_code ec;
  bhttp::read(s, buf, parser, ec);
  EXPECT_TRUE(ec) << "the body was cut short";
  EXPECT_LT(parser.get().body().size(), bytes.size());
  // The server serves others meanwhile.
  EXPECT_EQ(test::http_request(server->port(), "/healthz").result_int(), 200);
}

}  // namespace
}  // namespace pm
