#include "reference/gather/progress.h"

#include <unistd.h>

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

ProgressLine::ProgressLine(bool quiet, std::FILE* out, double plainIntervalSeconds)
    : quiet_(quiet), tty_(isatty(fileno(out)) != 0), out_(out), interval_(plainIntervalSeconds) {}

void ProgressLine::update(const GatherProgress& p) {
  last_ = p;
  if (quiet_) return;
  const double minGap = tty_ ? 0.2 : interval_;
  if (p.seconds - lastPrint_ < minGap && p.tilesDone < p.tilesTotal) return;
  lastPrint_ = p.seconds;
  print(p, false);
}

void ProgressLine::print(const GatherProgress& p, bool final) {
  const double pct = p.tilesTotal > 0 ? 100.0 * p.tilesDone / p.tilesTotal : 100.0;
  const double raysPerSecond = p.seconds > 0.0 ? p.raysCast / p.seconds : 0.0;
  const double pairFraction = p.pairsTotal > 0 ? double(p.pairsDone) / double(p.pairsTotal) : 1.0;
  const double eta = pairFraction > 0.0 ? p.seconds * (1.0 - pairFraction) / pairFraction : -1.0;
  std::fprintf(out_, "%sreference: %5.1f%%  tiles %d/%d  %.1f Mrays/s  elapsed %s  ETA %s%s", tty_ ? "\r" : "", pct,
               p.tilesDone, p.tilesTotal, raysPerSecond * 1e-6, formatDuration(p.seconds).c_str(),
               final && p.tilesDone == p.tilesTotal ? "0s" : formatDuration(eta).c_str(), tty_ ? "\033[K" : "\n");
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
