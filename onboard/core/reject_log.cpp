#include "reject_log.hpp"

namespace r2d {

void RejectLog::note(int channel, Reason reason, const char* detail) {
  int64_t& n = in_interval_[channel][static_cast<int>(reason)];
  if (n++ == 0 && out_ != nullptr) {
    std::fprintf(out_, "r2d-onboard: rejected %s message: %s%s%s\n",
                 names_[channel] ? names_[channel] : "?", reason_name(reason),
                 detail && *detail ? " - " : "", detail ? detail : "");
  }
}

void RejectLog::note_reanchored(int channel, int64_t step_us, int after) {
  if (out_ == nullptr) return;
  std::fprintf(out_,
               "r2d-onboard: %s stepped back %.6f s in time: re-anchored after %d older messages "
               "in a row\n",
               names_[channel] ? names_[channel] : "?", static_cast<double>(step_us) * 1e-6, after);
}

void RejectLog::close_interval() {
  for (int c = 0; c < kMaxInputChannels; ++c) {
    for (int r = 0; r < kNumReasons; ++r) {
      int64_t& n = in_interval_[c][r];
      if (n > 1 && out_ != nullptr) {
        std::fprintf(out_, "r2d-onboard: ... and %lld more %s messages rejected as %s\n",
                     static_cast<long long>(n - 1), names_[c] ? names_[c] : "?",
                     reason_name(static_cast<Reason>(r)));
      }
      n = 0;
    }
  }
  if (out_ != nullptr) std::fflush(out_);
}

}  // namespace r2d
