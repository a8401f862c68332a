// The real pmstream-server executable: start, stream, SIGTERM, exit status.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <regex>
#include <thread>

#include "process_util.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::ServerModels;
using test::read_all;
using test::spawn;
using test::wait_exit;
using test::wait_port;

TEST(ServerExeTest, HelpAndUsageErrors) {
  test::TempDir dir("exe-usage");
  const std::string log = (dir.path() / "log").string();
  EXPECT_EQ(wait_exit(spawn({"--help"}, log), 10), 0);
  EXPECT_NE(read_all(log).find("--models DIR"), std::string::npos);
  EXPECT_EQ(wait_exit(spawn({"--threads", "many", "--models", "x"}, log), 10), 2);
  EXPECT_NE(read_all(log).find("--threads"), std::string::npos);
  EXPECT_EQ(wait_exit(spawn({"--models", (dir.path() / "missing").string()}, log), 10), 1);
  EXPECT_NE(read_all(log).find("missing"), std::string::npos);
}

TEST(ServerExeTest, StreamsThenExitsZeroOnSigterm) {
  test::TempDir dir("exe-run");
  const std::string log = (dir.path() / "log").string();
  const pid_t pid = spawn({"--models", ServerModels::get().dir(), "--listen", "127.0.0.1:0",
                           "--threads", "2"}, log);
  const uint16_t port = wait_port(log);
  ASSERT_NE(port, 0) << read_all(log);
  const test::StreamResult r = test::stream(port, "/v1/stream/bunny");
  EXPECT_EQ(r.bytes, ServerModels::get()["bunny"].bytes);

  // A stream in progress gets 1001, and the process exits 0.
  test::WsClient slow(port);
  ASSERT_EQ(slow.handshake("/v1/stream/sphere?rate=5000"), 101);
  test::StreamResult cut;
  std::thread reader([&] { slow.read_all(cut); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t0 = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 5), 0);
  reader.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(4));
  EXPECT_EQ(cut.close_code, 1001);
  const std::string text = read_all(log);
  EXPECT_NE(text.find("event=session_end model=bunny"), std::string::npos) << text;
  // The peer is the client's address and port as accept() returned them.
  EXPECT_TRUE(std::regex_search(
      text, std::regex("event=session_end model=bunny peer=127\\.0\\.0\\.1:[1-9][0-9]* ")))
      << text;
  EXPECT_NE(text.find("outcome=complete"), std::string::npos) << text;
  EXPECT_NE(text.find("outcome=shutdown"), std::string::npos) << text;
  EXPECT_NE(text.find("event=stopped"), std::string::npos) << text;
}

}  // namespace
}  // namespace pm
