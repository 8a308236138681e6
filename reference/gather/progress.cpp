#include "reference/gather/progress.h"

#include <unistd.h>

#include <algorithm>
#include <string>

namespace rsmref {

namespace {

std::string formatDuration(double s) {
  if (!(s >= 0.0) || s > 1e8) return "?";
  const long t = static_cast<long>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof(buf), "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60)
    std::snprintf(buf, sizeof(buf), "%ldm%02lds", t / 60, t % 60);
  else
    std::snprintf(buf, sizeof(buf), "%lds", t);
  return buf;
}

}  // namespace

double etaSeconds(const GatherProgress& p) {
  if (p.pairsTotal == 0 || p.pairsDone >= p.pairsTotal) return 0.0;
  if (p.pairsDone == 0) return -1.0;
  return p.seconds * double(p.pairsTotal - p.pairsDone) / double(p.pairsDone);
}

double etaSeconds(const GatherProgress& p, int frameIndex, int frameCount) {
  const double thisFrame = etaSeconds(p);
  if (thisFrame < 0.0) return -1.0;
  return thisFrame + std::max(0, frameCount - 1 - frameIndex) * (p.seconds + thisFrame);
}

ProgressLine::ProgressLine(bool quiet, std::FILE* out, double plainIntervalSeconds)
    : quiet_(quiet), tty_(isatty(fileno(out)) != 0), out_(out), interval_(plainIntervalSeconds) {}

void ProgressLine::update(const GatherProgress& p) {
  last_ = p;
  if (quiet_) return;
  // Once a thirty-second of the pairs is done (a spread sample of the image), the whole run's estimate, once.
  if (!estimated_ && frameIndex_ == 0 && p.pairsTotal > 0 && p.pairsDone * 32 >= p.pairsTotal &&
      p.tilesDone < p.tilesTotal) {
    estimated_ = true;
    std::fprintf(out_, "%sreference: estimated total %s (from %d of %d tiles, spread over the image)%s\n",
                 tty_ ? "\r" : "", formatDuration(p.seconds + etaSeconds(p, frameIndex_, frameCount_)).c_str(),
                 p.tilesDone, p.tilesTotal, tty_ ? "\033[K" : "");
    std::fflush(out_);
  }
  const double minGap = tty_ ? 0.2 : interval_;
  if (p.seconds - lastPrint_ < minGap && p.tilesDone < p.tilesTotal) return;
  lastPrint_ = p.seconds;
  print(p, false);
}

void ProgressLine::print(const GatherProgress& p, bool final) {
  const double pct = p.tilesTotal > 0 ? 100.0 * p.tilesDone / p.tilesTotal : 100.0;
  const double raysPerSecond = p.seconds > 0.0 ? p.raysCast / p.seconds : 0.0;
  const double eta = etaSeconds(p, frameIndex_, frameCount_);
  const std::string frame =
      frameCount_ > 1 ? "  frame " + std::to_string(frameIndex_ + 1) + "/" + std::to_string(frameCount_) : "";
  std::fprintf(
      out_, "%sreference: %5.1f%%  tiles %d/%d%s  %.1f Mrays/s  elapsed %s  ETA %s%s", tty_ ? "\r" : "", pct,
      p.tilesDone, p.tilesTotal, frame.c_str(), raysPerSecond * 1e-6, formatDuration(p.seconds).c_str(),
      final && p.tilesDone == p.tilesTotal && frameIndex_ + 1 >= frameCount_ ? "0s" : formatDuration(eta).c_str(),
      tty_ ? "\033[K" : "\n");
  std::fflush(out_);
  printed_ = true;
}

void ProgressLine::finish() {
  if (quiet_) return;
  if (tty_) {
    print(last_, true);
    std::fputc('\n', out_);
  } else if (!printed_ || lastPrint_ != last_.seconds) {
    print(last_, true);
  }
  std::fflush(out_);
}

}  // namespace rsmref
