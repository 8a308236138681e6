#include "common/core/resources.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>

#include "common/core/error.h"

namespace rsmref {

namespace {

std::optional<MemoryLimit>& explicitLimit() {
  static std::optional<MemoryLimit> limit;
  return limit;
}

}  // namespace

double parseByteSize(const std::string& text, const std::string& what) {
  std::string s;
  for (char c : text)
    if (!std::isspace(static_cast<unsigned char>(c)))
      s += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  auto bad = [&]() -> double {
    throw Error(what + ": expected a size such as 512M, 8G or 1.5T (binary units), got '" + text + "'");
  };
  if (s.empty()) bad();
  if (s.size() >= 3 && s.compare(s.size() - 2, 2, "IB") == 0)
    s.resize(s.size() - 2);
  else if (s.size() >= 2 && s.back() == 'B')
    s.pop_back();
  double scale = 1;
  if (!s.empty()) {
    const char unit = s.back();
    const std::string units = "KMGTP";
    const size_t k = units.find(unit);
    if (k != std::string::npos) {
      scale = std::ldexp(1.0, 10 * static_cast<int>(k + 1));
      s.pop_back();
    }
  }
  if (s.empty() || s.find_first_not_of("0123456789.") != std::string::npos) bad();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (*end != '\0' || !std::isfinite(v) || !(v > 0)) bad();
  return v * scale;
}

std::string formatBytes(double bytes) {
  static const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  while (bytes >= 1024 && u < 6) {
    bytes /= 1024;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.3g %s", bytes, units[u]);
  return buf;
}

MemoryLimit memoryLimit() {
  if (explicitLimit()) return *explicitLimit();
  if (const char* env = std::getenv("RSMREF_MAX_MEMORY"); env && *env) {
    const std::string text = env;
    return {parseByteSize(text, "RSMREF_MAX_MEMORY"), "RSMREF_MAX_MEMORY=" + text};
  }
  const long pages = ::sysconf(_SC_PHYS_PAGES), pageSize = ::sysconf(_SC_PAGESIZE);
  const double ram = pages > 0 && pageSize > 0 ? double(pages) * double(pageSize) : 16.0 * (1 << 30);
  // A quarter left to the system and whatever else runs; above that the kernel's OOM killer decides instead.
  return {0.75 * ram, "default: 3/4 of the " + formatBytes(ram) + " of RAM"};
}

void setMemoryLimit(const std::string& flagValue) {
  if (flagValue.empty()) {
    explicitLimit().reset();
    return;
  }
  explicitLimit() = MemoryLimit{parseByteSize(flagValue, "--max-memory"), "--max-memory " + flagValue};
}

double imageReadBufferBytes(int width, int channels) {
  return std::max(std::ldexp(1.0, 26), 256.0 * width * channels * 4);
}

void MemoryEstimate::add(const std::string& what, double count, double bytesEach) {
  const double b = std::max(0.0, count) * bytesEach;
  parts_.push_back({what, b});
  total_ += b;
}

void MemoryEstimate::require(const std::string& command, const MemoryLimit& limit) const {
  if (total_ <= limit.bytes) return;
  std::vector<Part> largest = parts_;
  std::stable_sort(largest.begin(), largest.end(), [](const Part& a, const Part& b) { return a.bytes > b.bytes; });
  std::string detail;
  for (size_t i = 0; i < largest.size() && i < 3; ++i)
    if (largest[i].bytes > 0)
      detail += (detail.empty() ? "" : ", ") + largest[i].what + " " + formatBytes(largest[i].bytes);
  throw Error(command + ": needs about " + formatBytes(total_) + " (" + detail + "), over the memory limit of " +
              formatBytes(limit.bytes) + " (" + limit.source +
              "); use smaller sizes, or raise the limit with --max-memory SIZE or RSMREF_MAX_MEMORY");
}

}  // namespace rsmref
