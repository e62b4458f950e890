#pragma once
// A progress bar on stderr: redrawn in place on a terminal, a line every 10 % otherwise (logs, CI).

#include <chrono>
#include <cstdio>
#include <string>

#include <unistd.h>

namespace mmst::console {

class ProgressBar {
 public:
  explicit ProgressBar(std::string label) : label_(std::move(label)), tty_(::isatty(STDERR_FILENO)) {}

  /// `extra`: text after the bar (loss, rate).
  void Update(long long done, long long total, const std::string& extra = "") {
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double fraction = total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
    const int decile = static_cast<int>(fraction * 10);
    const bool finished = done >= total;
    if (tty_) {
      if (!finished && now - last_ < std::chrono::milliseconds(100)) return;
    } else if (!finished && decile == last_decile_) {
      return;
    }
    last_ = now;
    last_decile_ = decile;
    const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
    const double left = rate > 0 ? static_cast<double>(total - done) / rate : 0.0;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::string bar(static_cast<size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "%s%s [%s] %lld/%lld %.1f/s %.0fs left %s%s", tty_ ? "\r" : "", label_.c_str(), bar.c_str(),
                 done, total, rate, left, extra.c_str(), tty_ && !finished ? "" : "\n");
    std::fflush(stderr);
  }

 private:
  std::string label_;
  bool tty_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_{};
  int last_decile_ = -1;
};

}  // namespace mmst::console
