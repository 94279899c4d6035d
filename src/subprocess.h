// Private: the one way the library runs another program (ffmpeg for videos, gnuplot for plots).
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace pchekov {
namespace internal {

// A child process of `argv` (argv[0] looked up on PATH), started with posix_spawnp: its standard
// input is `input_fd` (-1: /dev/null), its output and error go to the file `log` (created or
// truncated), it runs in `folder` (empty: this process's), and `close_fds` are closed in it.
class Subprocess {
 public:
  // Throws pchekov::Error "cannot run NAME (reason)" when the program cannot be started.
  Subprocess(const std::vector<std::string>& argv, int input_fd, const std::string& log,
             const std::string& folder = "", const std::vector<int>& close_fds = {});
  ~Subprocess();  // waits for the child when Wait() was not called
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  // Waits for the child (once; later calls return the same): "" when it exited with status 0,
  // else "exited with status N" or "was killed".
  std::string Wait();
  int exit_status() const { return exit_status_; }  // after Wait(); -1 when killed
  // The last line of the log that is not blank (or only "^" markers), for error messages.
  std::string LastLogLine() const;

 private:
  pid_t pid_ = -1;
  int exit_status_ = -1;
  std::string log_;
};

}  // namespace internal
}  // namespace pchekov
