#include "subprocess.h"

#include <fcntl.h>
#include <spawn.h>
#include <spdlog/fmt/fmt.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "pchekov/error.h"

extern char** environ;

namespace pchekov {
namespace internal {

Subprocess::Subprocess(const std::vector<std::string>& argv, int input_fd, const std::string& log,
                       const std::string& folder, const std::vector<int>& close_fds)
    : log_(log) {
  std::vector<std::string> args = argv;
  std::vector<char*> pointers;
  for (std::string& a : args) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!folder.empty()) posix_spawn_file_actions_addchdir_np(&actions, folder.c_str());
  if (input_fd >= 0) {
    posix_spawn_file_actions_adddup2(&actions, input_fd, 0);
  } else {
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  }
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  for (int fd : close_fds) posix_spawn_file_actions_addclose(&actions, fd);
  const int err = ::posix_spawnp(&pid_, args[0].c_str(), &actions, nullptr, pointers.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) {
    pid_ = -1;
    throw Error("cannot run " + args[0] + " (" + std::strerror(err) + ")");
  }
}

Subprocess::~Subprocess() {
  if (pid_ > 0) Wait();
}

std::string Subprocess::Wait() {
  if (pid_ > 0) {
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  if (exit_status_ == 0) return "";
  return exit_status_ > 0 ? fmt::format("exited with status {}", exit_status_) : "was killed";
}

std::string Subprocess::LastLogLine() const {
  std::string last, line;
  std::ifstream in(log_);
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t^") != std::string::npos) last = line;
  }
  return last;
}

}  // namespace internal
}  // namespace pchekov
