// WriteFileAtomic under interruption and concurrency: the file under the final name is always a
// complete version, the previous one or the new one.
#include <dirent.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "pchekov/error.h"
#include "pchekov/io.h"

namespace pchekov {
namespace {

// a fresh empty folder under /tmp, removed with its files at destruction
class TempDir {
 public:
  TempDir() {
    char name[] = "/tmp/pchekov_atomic_XXXXXX";
    if (::mkdtemp(name) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = name;
  }
  ~TempDir() {
    for (const std::string& f : Files()) std::remove((path_ + "/" + f).c_str());
    ::rmdir(path_.c_str());
  }
  const std::string& path() const { return path_; }
  std::vector<std::string> Files() const {
    std::vector<std::string> out;
    if (DIR* d = ::opendir(path_.c_str())) {
      while (dirent* e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n != "." && n != "..") out.push_back(n);
      }
      ::closedir(d);
    }
    return out;
  }

 private:
  std::string path_;
};

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

long SizeOf(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 ? static_cast<long>(st.st_size) : -1;
}

TEST(AtomicWrite, WriterKilledMidwayLeavesThePreviousFileIntact) {
  TempDir dir;
  const std::string path = dir.path() + "/plan.json";
  const std::string previous = "{\"version\": 2, \"previous\": true}\n";
  WriteFileAtomic(path, previous);

  bool killed_midway = false;
  for (long size = 64L << 20; size <= (256L << 20) && !killed_midway; size *= 2) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0) << "fork failed";
    if (child == 0) {
      // the writer: one large file through WriteFileAtomic
      try {
        WriteFileAtomic(path, std::string(static_cast<size_t>(size), 'N'));
      } catch (...) {
        ::_exit(2);
      }
      ::_exit(0);
    }
    // kill it as soon as its temporary file has data, while it is still being written
    std::string temp;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      for (const std::string& f : dir.Files()) {
        if (f.rfind("plan.json.tmp.", 0) == 0 && SizeOf(dir.path() + "/" + f) > 0) temp = f;
      }
      if (!temp.empty()) break;
      int status = 0;
      if (::waitpid(child, &status, WNOHANG) == child) break;  // finished before we saw it
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    const bool was_killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;

    // whatever happened, the final name holds a complete version
    const std::string now = Read(path);
    if (was_killed && !temp.empty() && now == previous) {
      killed_midway = true;
      // the interrupted data sits under the temporary name only, never under the final name
      const long partial = SizeOf(dir.path() + "/" + temp);
      EXPECT_GE(partial, 0) << "temporary file vanished";
      EXPECT_LE(partial, size);
    } else {
      EXPECT_TRUE(now == previous || now == std::string(static_cast<size_t>(size), 'N'))
          << "the file under the final name is partial: " << now.size() << " of " << size
          << " bytes";
    }
    // leftovers of a killed writer are only temporary files
    for (const std::string& f : dir.Files()) {
      if (f != "plan.json") {
        EXPECT_EQ(f.rfind("plan.json.tmp.", 0), 0u) << f;
        std::remove((dir.path() + "/" + f).c_str());
      }
    }
    if (!killed_midway) WriteFileAtomic(path, previous);
  }
  EXPECT_TRUE(killed_midway) << "could not interrupt the writer midway";
  EXPECT_EQ(Read(path), previous);
  // and the next write goes through
  WriteFileAtomic(path, "next\n");
  EXPECT_EQ(Read(path), "next\n");
  EXPECT_EQ(dir.Files(), std::vector<std::string>{"plan.json"});
}

TEST(AtomicWrite, ConcurrentWritersOfOnePathNeverMixTheirData) {
  TempDir dir;
  const std::string path = dir.path() + "/exec.json";
  const size_t size = 256 * 1024;
  WriteFileAtomic(path, std::string(size, 'A'));
  std::atomic<bool> done{false};
  std::atomic<int> bad{0}, reads{0};
  std::vector<std::string> errors(2);
  auto writer = [&](char c, std::string* error) {
    try {
      for (int k = 0; k < 40; ++k) WriteFileAtomic(path, std::string(size, c));
    } catch (const Error& e) {
      *error = e.what();
    }
  };
  std::thread reader([&] {
    while (!done) {
      const std::string s = Read(path);
      ++reads;
      const bool whole = s.size() == size && (s == std::string(size, 'A') ||
                                              s == std::string(size, 'B') ||
                                              s == std::string(size, 'C'));
      if (!whole) ++bad;
    }
  });
  std::thread b(writer, 'B', &errors[0]), c(writer, 'C', &errors[1]);
  b.join();
  c.join();
  done = true;
  reader.join();
  EXPECT_EQ(errors[0], "");
  EXPECT_EQ(errors[1], "");
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(bad.load(), 0) << "a reader saw a partial or mixed file";
  const std::string last = Read(path);
  EXPECT_TRUE(last == std::string(size, 'B') || last == std::string(size, 'C'));
  EXPECT_EQ(dir.Files(), std::vector<std::string>{"exec.json"}) << "temporary files left";
}

TEST(AtomicWrite, FailedRenameRemovesTheTemporaryFileAndNamesThePath) {
  TempDir dir;
  // the final name is a non-empty folder: the rename fails
  const std::string target = dir.path() + "/out";
  ASSERT_EQ(::mkdir(target.c_str(), 0755), 0);
  const std::string inside = target + "/keep";
  std::ofstream(inside) << "kept";
  try {
    WriteFileAtomic(target, "data");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'" + target + "'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dir.Files(), std::vector<std::string>{"out"}) << "temporary file left behind";
  EXPECT_EQ(Read(inside), "kept");
  std::remove(inside.c_str());
  ::rmdir(target.c_str());
}

}  // namespace
}  // namespace pchekov
