// pmstream-build's peak_memory_bytes must be its own peak, not one inherited from whatever
// started it: Linux carries getrusage's ru_maxrss over fork and exec.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_meshes.h"
#include "tools/tool_runner.h"

namespace pm::test {
namespace {

TEST(PeakMemoryTest, BuildDoesNotReportTheLaunchersPeak) {
  const ScratchDir dir("PeakMemoryTest");
  const std::string json_path = dir.file("out.json");
  std::vector<std::string> args = {PM_BUILD_EXE, sample_path(), "-o", dir.file("out.pm"), "--json"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  constexpr size_t kLauncherBytes = size_t(200) << 20;

  // The child plays a 200 MB launcher: it touches every page, then execs the tool. Only
  // async-signal-safe calls between fork and exec.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    void* p = mmap(nullptr, kLauncherBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS,
                   -1, 0);
    if (p == MAP_FAILED) _exit(120);
    std::memset(p, 1, kLauncherBytes);
    const int fd = open(json_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0 || dup2(fd, STDOUT_FILENO) < 0) _exit(121);
    execv(argv[0], argv.data());
    _exit(122);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  const nlohmann::json report = nlohmann::json::parse(read_text(json_path));
  const uint64_t peak = report.at("peak_memory_bytes").get<uint64_t>();
  EXPECT_GT(peak, 0u);
  // The bundled sample needs a few MB; the old ru_maxrss figure was over 200 MB.
  EXPECT_LT(peak, kLauncherBytes / 2) << "peak_memory_bytes " << peak;
}

}  // namespace
}  // namespace pm::test
