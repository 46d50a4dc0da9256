// A token bucket: at most `burst` messages at once and `per_second` on average. The server keeps
// one per connection; a connection that exceeds it is closed.
#pragma once

#include <algorithm>

namespace endoproto::navigate {

class RateLimit {
 public:
  RateLimit(double per_second, double burst) : rate_(per_second), burst_(burst), tokens_(burst) {}

  // Whether one more message at time now_s (any monotonic clock, s) stays within the bound.
  bool admit(double now_s) {
    if (last_s_ >= 0.0) tokens_ = std::min(burst_, tokens_ + std::max(0.0, now_s - last_s_) * rate_);
    last_s_ = now_s;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

 private:
  double rate_, burst_, tokens_;
  double last_s_ = -1.0;
};

}  // namespace endoproto::navigate
