#include "pchekov/io.h"

#include <fcntl.h>
#include <spdlog/fmt/fmt.h>
#include <unistd.h>

#include <atomic>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "pchekov/error.h"

namespace pchekov {

Eigen::VectorXd ParseVector(const std::string& text, const std::string& what) {
  std::vector<double> values;
  size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == ',' || std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < text.size() && text[end] != ',' && !std::isspace(static_cast<unsigned char>(text[end]))) {
      ++end;
    }
    const std::string token = text.substr(i, end - i);
    char* stop = nullptr;
    const double v = std::strtod(token.c_str(), &stop);
    if (stop != token.c_str() + token.size() || token.empty()) {
      throw Error(what + ": '" + token + "' is not a number");
    }
    // overflow gives +-inf; underflow gives a subnormal or zero, which is a value like any other
    // (rejecting it made a subnormal fail to parse once printed in decimal)
    if (!std::isfinite(v)) {
      throw Error(what + ": '" + token + "' is not a finite number");
    }
    values.push_back(v);
    i = end;
  }
  if (values.empty()) throw Error(what + ": no values given");
  return Eigen::Map<Eigen::VectorXd>(values.data(), values.size());
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  if (path.empty()) throw Error("WriteFileAtomic: empty output path");
  // unique per process and call, so that two threads writing the same path do not share a file
  static std::atomic<unsigned long> counter{0};
  const std::string tmp = fmt::format("{}.tmp.{}.{}", path, ::getpid(), counter.fetch_add(1));
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) {
    throw Error("cannot write '" + path + "': " + std::strerror(errno));
  }
  const bool written = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const bool flushed = std::fflush(f) == 0 && ::fsync(fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!written || !flushed || !closed) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw Error("cannot write '" + path + "': " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw Error("cannot write '" + path + "': " + std::strerror(err));
  }
  // make the rename itself durable (best effort: a folder that cannot be opened is no error)
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace pchekov
