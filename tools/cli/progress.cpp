// tools/cli/progress.cpp — see progress.h.
#include "tools/cli/progress.h"

#include <cmath>

namespace stacom::cli {

namespace {
constexpr int kBarWidth = 24;
}

std::string format_duration(double seconds) {
  char buf[32];
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60)
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
  else
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(seconds / 60), int(std::fmod(seconds, 60.0)));
  return buf;
}

ProgressReporter::ProgressReporter(bool terminal, bool quiet, std::FILE* out)
    : terminal_(terminal), quiet_(quiet), out_(out), start_(std::chrono::steady_clock::now()), stage_start_(start_) {}

double ProgressReporter::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressReporter::clear_bar() {
  if (bar_drawn_) std::fprintf(out_, "\r\033[K");
  bar_drawn_ = false;
}

void ProgressReporter::log(const std::string& line) {
  if (quiet_) return;
  clear_bar();
  std::fprintf(out_, "stacom: %s\n", line.c_str());
  std::fflush(out_);
}

void ProgressReporter::update(const Progress& p) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  const bool new_stage = p.stage != stage_;
  if (new_stage) {
    stage_ = p.stage;
    stage_start_ = now;
    last_tenth_ = -1;
  }
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double in_stage = std::chrono::duration<double>(now - stage_start_).count();
  // ETA from the mean time per finished step of this stage.
  const double eta = p.step > 0 && p.steps > 0 ? in_stage / p.step * (p.steps - p.step) : NAN;
  if (terminal_) {
    std::string bar;
    if (p.steps > 0) {
      const int filled = p.step * kBarWidth / p.steps;
      bar = " [" + std::string(size_t(filled), '#') + std::string(size_t(kBarWidth - filled), '.') + "] " +
            std::to_string(p.step) + "/" + std::to_string(p.steps);
    }
    std::fprintf(out_, "\r\033[K%-9s%s  elapsed %s  ETA %s%s%s", p.stage.c_str(), bar.c_str(),
                 format_duration(elapsed).c_str(), p.steps > 0 ? format_duration(eta).c_str() : "-",
                 p.detail.empty() ? "" : "  ", p.detail.c_str());
    std::fflush(out_);
    bar_drawn_ = true;
    return;
  }
  // Plain lines: the stage's start, then every tenth of its steps.
  const int tenth = p.steps > 0 ? p.step * 10 / p.steps : 0;
  if (!new_stage && tenth == last_tenth_) return;
  last_tenth_ = tenth;
  if (p.steps > 0)
    std::fprintf(out_, "stacom: %s step %d/%d, elapsed %s, ETA %s%s%s\n", p.stage.c_str(), p.step, p.steps,
                 format_duration(elapsed).c_str(), format_duration(eta).c_str(), p.detail.empty() ? "" : ", ",
                 p.detail.c_str());
  else
    std::fprintf(out_, "stacom: %s, elapsed %s\n", p.stage.c_str(), format_duration(elapsed).c_str());
  std::fflush(out_);
}

void ProgressReporter::finish() {
  if (quiet_) return;
  clear_bar();
}

}  // namespace stacom::cli
