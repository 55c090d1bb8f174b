// A text progress bar on stderr for long commands (synth, train, calibrate). Redraws in place
// on a terminal; on a pipe or file it prints a line every 10 % so logs stay short.
#ifndef MESHSTEER_APPS_PROGRESS_BAR_H_
#define MESHSTEER_APPS_PROGRESS_BAR_H_

#include <string>

namespace meshsteer {

class ProgressBar {
 public:
  explicit ProgressBar(std::string title);
  ~ProgressBar();  // finishes the line
  void Update(double fraction, const std::string& stage);

 private:
  std::string title_;
  bool tty_ = false;
  int last_decile_ = -1;
  int last_width_ = -1;
  std::string last_stage_;
};

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_PROGRESS_BAR_H_
