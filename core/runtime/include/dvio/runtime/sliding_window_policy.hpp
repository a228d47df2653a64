// The kernel's default clone policy when no clone-policy plugin is configured
// (Kernel::clonePolicy() == nullptr): every frame becomes a clone, and once the window holds more
// than `max_clones` (the frame's owner says how many: Kernel::offerFrame) the oldest clone leaves
// it, its features updated with all their measurements (the standard MSCKF of Mourikis &
// Roumeliotis).  The keyframe plugin (paper §III.F) replaces it.
#pragma once

#include "dvio/roles.hpp"

namespace dvio {

class SlidingWindowPolicy final : public ClonePolicy {
 public:
  explicit SlidingWindowPolicy(int max_clones = 11) : max_clones_(max_clones) {}
  int maxClones() const { return max_clones_; }
  void setMaxClones(int n) { max_clones_ = n; }

  bool acceptFrame(const FrameSummary&, const State&) override { return true; }
  bool needsMarginalization(const State& s) const override {
    return static_cast<int>(s.clones().size()) > max_clones_;
  }
  MarginalizationPlan planMarginalization(const State& s) override {
    MarginalizationPlan plan;
    if (!s.clones().empty()) plan.remove_time = s.clones().begin()->first;
    return plan;  // measurement_times empty: use every measurement
  }

 private:
  int max_clones_;
};

}  // namespace dvio
