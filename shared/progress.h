#pragma once
// Progress of long work (train, evaluate, collect) on standard error: on a terminal one line
// redrawn in place, at most every 0.2 s; anywhere else (a log file, a Slurm job) a plain line
// every `every` seconds, the first within 3 s, so logs stay readable; nothing when quiet.
// Callers ask due() as often as they like (it only reads the clock) and build the line's text
// only when it says yes: the work's own loop stays free of I/O.
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

namespace poce {

class Progress {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr double kRedrawSeconds = 0.2, kFirstPlainSeconds = 3.0;

  Progress(double every_seconds, bool quiet) : every_(every_seconds), quiet_(quiet), tty_(::isatty(STDERR_FILENO)) {}
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  bool terminal() const { return tty_; }
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  // Whether a line is due now.
  bool due() const {
    if (quiet_) return false;
    const double now = seconds();
    if (tty_) return now - last_ >= kRedrawSeconds || !shown_;
    return now - last_ >= (shown_ ? every_ : std::min(every_, kFirstPlainSeconds));
  }
  // The current state: redrawn in place on a terminal (cut to its width), else a line of its own.
  void show(const std::string& text) {
    if (quiet_) return;
    last_ = seconds();
    shown_ = true;
    if (!tty_) {
      std::fprintf(stderr, "%s\n", text.c_str());
      std::fflush(stderr);
      return;
    }
    std::fprintf(stderr, "\r%s\033[K", text.substr(0, width() - 1).c_str());
    std::fflush(stderr);
    open_ = true;
  }
  // A line that stays (an evaluation's result): printed in every mode but quiet.
  void note(const std::string& text) {
    if (quiet_) return;
    finish();
    std::fprintf(stderr, "%s\n", text.c_str());
    std::fflush(stderr);
  }
  // Ends the line drawn in place, so that what follows starts on a line of its own.
  void finish() {
    if (!open_) return;
    std::fprintf(stderr, "\n");
    std::fflush(stderr);
    open_ = false;
  }

 private:
  static size_t width() {
    winsize size{};
    return ::ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 20 ? size.ws_col : 120;
  }

  double every_;
  bool quiet_, tty_;
  Clock::time_point start_ = Clock::now();
  double last_ = 0;
  bool shown_ = false, open_ = false;
};

// "42 s", "3 min 05 s", "2 h 07 min": a duration as a person reads it.
inline std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char text[32];
  if (s < 60) std::snprintf(text, sizeof text, "%ld s", s);
  else if (s < 3600) std::snprintf(text, sizeof text, "%ld min %02ld s", s / 60, s % 60);
  else std::snprintf(text, sizeof text, "%ld h %02ld min", s / 3600, s / 60 % 60);
  return text;
}

}  // namespace poce
