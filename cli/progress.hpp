#pragma once
// Small helpers shared by the commands that report progress on stderr.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "demcal/calibration/campaign.hpp"

namespace demcal::cli {

/// m:ss, or h:mm:ss from an hour on.
inline std::string clock_text(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

/// Progress on stderr (stdout carries the report): on a terminal a bar with ETA redrawn in place
/// for each batch of runs; otherwise (a log file, a pipe) one plain line per event.
class CampaignProgressPrinter {
public:
  explicit CampaignProgressPrinter(std::string who)
      : who_(std::move(who)), tty_(::isatty(STDERR_FILENO) == 1) {}

  void operator()(const calibration::Progress& p) {
    const bool batch = p.total > 0 && (p.stage == calibration::Progress::Stage::evaluate ||
                                       p.stage == calibration::Progress::Stage::refine ||
                                       p.stage == calibration::Progress::Stage::verify);
    const bool whole = p.stage == calibration::Progress::Stage::plan ||
                       p.stage == calibration::Progress::Stage::done;
    const std::string where = whole ? std::string("campaign")
                                    : "round " + std::to_string(p.round) + " " + to_string(p.stage);
    if (!tty_) {
      std::string line = who_ + ": " + where + ": " + p.message;
      if (batch && p.done > 0) {
        line += " [" + std::to_string(p.done) + "/" + std::to_string(p.total);
        if (p.eta_s && p.done < p.total) line += ", ETA " + clock_text(*p.eta_s);
        line += "]";
      }
      std::fprintf(stderr, "%s\n", line.c_str());
      std::fflush(stderr);
      return;
    }
    if (!batch) {
      end_bar();
      std::fprintf(stderr, "%s: %s\n", where.c_str(), p.message.c_str());
      return;
    }
    // A failure is worth a line of its own above the bar: the bar only counts it.
    if (p.done < done_) failed_ = 0; // a new batch
    if (p.failed > failed_) {
      end_bar();
      std::fprintf(stderr, "%s: %s\n", where.c_str(), p.message.c_str());
    }
    failed_ = p.failed;
    done_ = p.done;
    constexpr std::size_t kWidth = 30;
    const std::size_t filled = p.total ? kWidth * p.done / p.total : kWidth;
    std::string bar(filled, '#');
    bar.append(kWidth - filled, '-');
    std::string line = where + " [" + bar + "] " + std::to_string(p.done) + "/" +
                       std::to_string(p.total) + " runs";
    if (p.reused) line += ", " + std::to_string(p.reused) + " reused";
    if (p.failed) line += ", " + std::to_string(p.failed) + " failed";
    line += p.eta_s && p.done < p.total ? ", ETA " + clock_text(*p.eta_s)
                                        : ", " + clock_text(p.elapsed_s) + " elapsed";
    // \r and clear-to-end-of-line: the bar is redrawn in place.
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
    std::fflush(stderr);
    open_ = p.done < p.total;
    if (!open_) std::fprintf(stderr, "\n");
  }

  void end_bar() {
    if (open_) std::fprintf(stderr, "\n");
    open_ = false;
  }

private:
  std::string who_;
  bool tty_;
  bool open_ = false;
  std::size_t failed_ = 0, done_ = 0; // of the batch last drawn
};

} // namespace demcal::cli
