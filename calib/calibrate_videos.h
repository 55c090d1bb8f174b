// Board detection over whole inputs (one video file or image folder per camera), the front end
// of `meshsteer calibrate`. Frames are synchronised by index: frame k of every input shows the
// same instant (image folders: files sorted by name).
#ifndef MESHSTEER_CALIB_CALIBRATE_VIDEOS_H_
#define MESHSTEER_CALIB_CALIBRATE_VIDEOS_H_

#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/board_detect.h"
#include "calib/calibrate.h"

namespace meshsteer::calib {

struct DetectInputsOptions {
  DetectOptions detect;
  // Look at every `stride`-th frame (1 = all); with max_frames > 0 the stride grows so that at
  // most max_frames frames per input are searched (long videos).
  int stride = 1;
  int max_frames = 600;
  int num_threads = 2;  // inputs are detected in parallel, one detector per thread
  ProgressCallback progress;  // stage "detect", item = camera name, done/total frames
  std::string Check() const;
};

// One CameraDetections per input, named after the file or folder (stem), or `names` if given
// (same length). InputError: unreadable video, empty folder, unreadable image (names the file
// and frame), inputs of different image sizes within one camera, a board never found in any
// input (with a hint about size, dictionary and legacy layout).
std::vector<CameraDetections> DetectBoardInInputs(const DetectInputsOptions& options,
                                                  const Board& board,
                                                  const std::vector<std::string>& inputs,
                                                  const std::vector<std::string>& names = {});

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_CALIBRATE_VIDEOS_H_
