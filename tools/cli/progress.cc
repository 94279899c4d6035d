#include "progress.h"

#include <unistd.h>

#include <cstdio>
#include <spdlog/fmt/fmt.h>

namespace pchekov::cli {

ProgressReport::ProgressReport(std::string label, std::string unit, int total, int already)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      already_(already),
      tty_(isatty(fileno(stderr))),
      start_(std::chrono::steady_clock::now()) {}

double ProgressReport::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

double ProgressReport::Eta(int finished) const {
  const int done_here = finished - already_;
  return done_here > 0 ? elapsed() * (total_ - finished) / done_here : 0;
}

void ProgressReport::Update(int finished, const std::string& line) {
  if (tty_) {
    const int width = 30;
    const int filled = total_ > 0 ? width * finished / total_ : width;
    fmt::print(stderr, "\r{} [{}{}] {}/{} {}, {:.0f} s elapsed, ETA {}   ", label_,
               std::string(filled, '#'), std::string(width - filled, '.'), finished, total_,
               unit_, elapsed(), Duration(Eta(finished)));
    if (finished == total_) fmt::print(stderr, "\n");
  } else if (!line.empty()) {
    fmt::print(stderr, "{}\n", line);
  }
  std::fflush(stderr);
}

std::string ProgressReport::Duration(double s) {
  if (s < 120) return fmt::format("{:.0f} s", s);
  if (s < 7200) return fmt::format("{:.0f} min", s / 60);
  return fmt::format("{:.1f} h", s / 3600);
}

}  // namespace pchekov::cli
