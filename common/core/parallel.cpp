#include "common/core/parallel.h"

#include <pmmintrin.h>
#include <xmmintrin.h>

#include <tbb/global_control.h>

namespace rsmref {

void enableFlushDenormals() {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

ThreadLimit::ThreadLimit(int n) {
  if (n > 0) control_ = new tbb::global_control(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(n));
}

ThreadLimit::~ThreadLimit() { delete static_cast<tbb::global_control*>(control_); }

}  // namespace rsmref
