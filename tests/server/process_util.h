// Child processes for the tests that run real executables (pmstream-server, nginx).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server_test_util.h"

namespace pm::test {

inline std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A child process running `exe` (default: pmstream-server) with `args`, stdout and stderr
// into `log`.
inline pid_t spawn(const std::vector<std::string>& args, const std::string& log,
                   const std::string& exe = PM_SERVER_EXE) {
  // Everything allocated before fork(): the child of a threaded process only execs.
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// Exit status, or -1 if it did not exit (normally) within `seconds` (then it is killed).
inline int wait_exit(pid_t pid, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

// The port from the "event=listening ... port=N" log line, or 0.
inline uint16_t wait_port(const std::string& log) {
  uint16_t port = 0;
  test::eventually([&] {
    const std::string text = read_all(log);
    const size_t at = text.find("event=listening");
    if (at == std::string::npos) return false;
    const size_t p = text.find(" port=", at);
    port = uint16_t(std::stoi(text.substr(p + 6)));
    return true;
  }, 10);
  return port;
}

}  // namespace pm::test
