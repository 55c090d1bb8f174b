#include "apps/progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace meshsteer {

ProgressBar::ProgressBar(std::string title)
    : title_(std::move(title)), tty_(isatty(fileno(stderr)) != 0) {}

ProgressBar::~ProgressBar() {
  if (tty_ && last_width_ >= 0) std::fputc('\n', stderr);
}

void ProgressBar::Update(double fraction, const std::string& stage) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  if (tty_) {
    if (filled == last_width_ && stage == last_stage_) return;
    std::fprintf(stderr, "\r%s [%-*s] %3d%% %-24.24s", title_.c_str(), kWidth,
                 std::string(filled, '#').c_str(), static_cast<int>(fraction * 100 + 0.5),
                 stage.c_str());
    std::fflush(stderr);
  } else {
    const int decile = static_cast<int>(fraction * 10);
    if (decile == last_decile_) return;
    last_decile_ = decile;
    std::fprintf(stderr, "%s: %3d%% %s\n", title_.c_str(), decile * 10, stage.c_str());
  }
  last_width_ = filled;
  last_stage_ = stage;
}

}  // namespace meshsteer
