// docker/nginx.conf for real: two pmstream-server processes behind nginx on loopback, with the
// config's upstream addresses and listen port replaced. Skipped when nginx is not installed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <vector>

#include <sys/wait.h>
#include <filesystem>

#include "process_util.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::ServerModels;

std::string find_nginx() {
  for (const char* p : {"/usr/sbin/nginx", "/usr/local/sbin/nginx", "/usr/local/nginx/sbin/nginx",
                        "/usr/bin/nginx"}) {
    if (access(p, X_OK) == 0) return p;
  }
  return "";
}

// A port nothing listens on. Without SO_REUSEADDR: with it, bind(0) may hand out the port of
// a listening replica, and the test would then talk to the replica instead of nginx.
uint16_t free_port() {
  test::net::io_context ioc;
  test::tcp::acceptor a(ioc);
  a.open(test::tcp::v4());
  a.bind({test::net::ip::make_address("127.0.0.1"), 0});
  return a.local_endpoint().port();
}

// Kills and reaps the spawned processes however the test ends (an ASSERT returns early).
struct Children {
  std::vector<pid_t> pids;
  ~Children() {
    for (pid_t p : pids) kill(p, SIGKILL);
    for (pid_t p : pids) waitpid(p, nullptr, 0);
  }
};

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) {
    s.replace(at, from.size(), to);
  }
}

int metric(uint16_t port, const std::string& name) {
  const std::string text = test::http_request(port, "/metrics").body();
  const size_t at = text.find("\n" + name + " ");
  return at == std::string::npos ? -1 : std::stoi(text.substr(at + name.size() + 2));
}

TEST(NginxTest, StreamsThroughTheLoadBalancer) {
  const std::string nginx = find_nginx();
  if (nginx.empty()) GTEST_SKIP() << "nginx is not installed (scripts/setup.sh installs it)";
  test::TempDir dir("nginx");
  const std::string t = dir.str();

  // Two replicas over the same models folder, with compose.yaml's --frame-time 0 and a spool
  // folder of their own (compose.yaml: each container's /var/tmp).
  const std::string log1 = t + "/server1.log", log2 = t + "/server2.log";
  const pid_t s1 = test::spawn({"--models", ServerModels::get().dir(), "--listen", "127.0.0.1:0",
                                "--threads", "1", "--frame-time", "0", "--spool", t}, log1);
  const pid_t s2 = test::spawn({"--models", ServerModels::get().dir(), "--listen", "127.0.0.1:0",
                                "--threads", "1", "--frame-time", "0", "--spool", t}, log2);
  Children children{{s1, s2}};
  const uint16_t p1 = test::wait_port(log1), p2 = test::wait_port(log2);
  ASSERT_NE(p1, 0) << test::read_all(log1);
  ASSERT_NE(p2, 0) << test::read_all(log2);

  // The compose file's config with loopback addresses, inside a non-root main config.
  std::string site = test::read_all(std::string(PM_DOCKER_DIR) + "/nginx.conf");
  ASSERT_NE(site.find("server pmstream-1:8080;"), std::string::npos);
  ASSERT_NE(site.find("listen 80;"), std::string::npos);
  const uint16_t port = free_port();
  replace_all(site, "pmstream-1:8080", "127.0.0.1:" + std::to_string(p1));
  replace_all(site, "pmstream-2:8080", "127.0.0.1:" + std::to_string(p2));
  replace_all(site, "listen 80;", "listen 127.0.0.1:" + std::to_string(port) + ";");
  test::write_file(t + "/pmstream.conf", std::vector<uint8_t>(site.begin(), site.end()));
  const std::string main_conf =
      "daemon off;\nworker_processes 1;\npid " + t + "/nginx.pid;\nerror_log " + t +
      "/error.log warn;\nevents { worker_connections 512; }\nhttp {\n  access_log " + t +
      "/access.log;\n  client_body_temp_path " + t + "/body;\n  proxy_temp_path " + t +
      "/proxy;\n  fastcgi_temp_path " + t + "/fastcgi;\n  uwsgi_temp_path " + t +
      "/uwsgi;\n  scgi_temp_path " + t + "/scgi;\n  include " + t + "/pmstream.conf;\n}\n";
  test::write_file(t + "/nginx.conf", std::vector<uint8_t>(main_conf.begin(), main_conf.end()));
  const pid_t ng = test::spawn({"-p", t, "-e", t + "/error.log", "-c", t + "/nginx.conf"},
                               t + "/nginx.out", nginx);
  children.pids.push_back(ng);
  // nginx writes its pid file once it listens.
  const bool up = test::eventually(
      [&] {
        return std::filesystem::exists(t + "/nginx.pid") &&
               test::http_request(port, "/healthz").result_int() == 200;
      },
      10);
  EXPECT_TRUE(up) << test::read_all(t + "/nginx.out") << test::read_all(t + "/error.log");

  if (up) {
    // WebSocket streams through the proxy: the bytes are the file, the close is clean.
    const test::TestModel& bunny = ServerModels::get()["bunny"];
    constexpr int kStreams = 4;
    for (int i = 0; i < kStreams; ++i) {
      const test::StreamResult r = test::stream(port, "/v1/stream/bunny");
      ASSERT_EQ(r.status, 101) << r.refusal_body << r.error << test::read_all(t + "/access.log")
                               << test::read_all(t + "/error.log") << test::read_all(t + "/nginx.out");
      EXPECT_EQ(r.bytes, bunny.bytes);
      EXPECT_EQ(r.end["reason"], "complete");
      EXPECT_EQ(r.close_code, 1000);
      EXPECT_EQ(test::check_stream(r.bytes, true), "");
    }
    // Refusals pass through as HTTP statuses.
    EXPECT_EQ(test::stream(port, "/v1/stream/..%2Fetc").status, 404);
    // Both replicas took streams.
    const int n1 = metric(p1, "pmstream_sessions_total"), n2 = metric(p2, "pmstream_sessions_total");
    EXPECT_EQ(n1 + n2, kStreams);
    EXPECT_GT(n1, 0);
    EXPECT_GT(n2, 0);
    // Plain HTTP with a range, through the proxy.
    auto res = test::http_request(port, "/v1/models/bunny.pm",
                                  {{boost::beast::http::field::range, "bytes=0-99"}});
    EXPECT_EQ(res.result_int(), 206);
    EXPECT_EQ(res.body(), std::string(bunny.bytes.begin(), bunny.bytes.begin() + 100));
  }

  kill(ng, SIGTERM);
  EXPECT_EQ(test::wait_exit(ng, 5), 0);
  kill(s1, SIGTERM);
  kill(s2, SIGTERM);
  EXPECT_EQ(test::wait_exit(s1, 5), 0);
  EXPECT_EQ(test::wait_exit(s2, 5), 0);
  children.pids.clear();  // reaped
}

}  // namespace
}  // namespace pm
