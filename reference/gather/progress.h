#pragma once
// The progress line of a long gather on stderr: tiles, rays/s and ETA. On a terminal it rewrites one line
// (\r); otherwise (a log file, a job runner) it prints a plain line every few seconds; quiet prints nothing.
#include <chrono>
#include <cstdio>

#include "reference/gather/gather.h"

namespace rsmref {

// Seconds left in this gather: the time per pair so far times the pairs left (tiles run in spreadOrder, so the
// pairs done are a fair sample of the image); < 0 before any pair is done.
double etaSeconds(const GatherProgress& p);
// With frames (--pixel-samples): frame `index` of `count` in progress, the later ones taking as long as this one.
double etaSeconds(const GatherProgress& p, int frameIndex, int frameCount);

class ProgressLine {
 public:
  explicit ProgressLine(bool quiet, std::FILE* out = stderr, double plainIntervalSeconds = 5.0);
  // This gather is frame index of count (its ETA includes the later frames).
  void setFrame(int index, int count) {
    frameIndex_ = index;
    frameCount_ = count;
  }
  // Reports one update (GatherRun::onProgress).
  void update(const GatherProgress& p);
  // Ends the line (a final update and a newline on a terminal).
  void finish();

 private:
  void print(const GatherProgress& p, bool final);
  bool quiet_, tty_;
  std::FILE* out_;
  double interval_;
  double lastPrint_ = -1e9;
  bool printed_ = false, estimated_ = false;
  int frameIndex_ = 0, frameCount_ = 1;
  GatherProgress last_;
};

}  // namespace rsmref
