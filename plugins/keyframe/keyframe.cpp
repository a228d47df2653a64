// keyframe: the keyframe selection and marginalization of paper §III.F as the kernel's clone policy
// (Kernel::clonePolicy()).  The visual MSCKF asks it for every frame whether to clone, and while the
// window is over capacity which clone to remove and with which clones' measurements the leaving
// features are updated.  The logic is in keyframe_policy.hpp (unit-tested in tests/plugins_keyframe).
//
// Note to the visual MSCKF (plugins/visual_msckf): the roles.hpp contract is used unchanged.
// acceptFrame() must see every frame, in order (FrameSummary::lost / previous are frame-to-frame
// counts; the policy accumulates them since the last keyframe), and the newest clone of the window
// must be the last accepted keyframe.  The plan's measurement_times always hold two clones (oldest,
// second-latest), so a feature needs both to be updated when the oldest leaves.
#include <cmath>
#include <sstream>
#include <string>

#include "dvio/log.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"
#include "keyframe_policy.hpp"

namespace {

namespace kf = dvio::keyframe;

using dvio::fmtNum;

class KeyframePlugin final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override {
    return {"keyframe", "1.0.0",
            "keyframe selection and two-pose marginalization (paper Sec. III.F, Fig. 3) as the clone policy",
            {dvio::Role::ClonePolicy}};
  }

  void declare(dvio::ParamSchema& s) const override {
    s.add("min_features", 50, "", "a keyframe needs at least this many tracked features");
    s.add("min_translation", 0.1, "m", "a keyframe needs at least this translation since the last keyframe (filter estimate)");
    s.add("translation_mode", "horizontal", "how the translation is measured: horizontal (x, y in G) or 3d",
          {"horizontal", "3d"});
    s.add("min_lost_ratio", 0.1, "",
          "a keyframe needs at least this fraction of the features gone (floating point), see lost_reference");
    s.add("lost_reference", "keyframe",
          "what the lost fraction is counted from: keyframe (lost since the last keyframe) or frame (the previous frame only)",
          {"keyframe", "frame"});
    s.add("max_keyframes", 15, "", "clone window size; beyond it the oldest keyframe is marginalized");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("min_features", 0.0, 1e5);
    s.range("min_translation", 0.0, 1000.0);
    s.range("min_lost_ratio", 0.0, 1.0);
    s.range("max_keyframes", 2.0, 1000.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    // Every rejected value names the file, line and key (Params::invalid and its checks).
    kf::KeyframeOptions o;
    o.min_features = p.atLeast("min_features", 0);
    o.min_translation = p.nonNegative("min_translation");
    o.translation_mode =
        p.get<std::string>("translation_mode") == "3d" ? kf::TranslationMode::ThreeD : kf::TranslationMode::Horizontal;
    o.min_lost_ratio = p.get<double>("min_lost_ratio");
    if (!(o.min_lost_ratio >= 0.0 && o.min_lost_ratio <= 1.0))
      throw p.invalid("min_lost_ratio", "must be between 0 and 1 inclusive (got " + fmtNum(o.min_lost_ratio) + ")");
    o.lost_reference =
        p.get<std::string>("lost_reference") == "frame" ? kf::LostReference::Frame : kf::LostReference::Keyframe;
    // Fig. 3 needs an oldest and a second-latest keyframe distinct from each other.
    o.max_keyframes = p.atLeast("max_keyframes", 2);
    policy_.setOptions(o);
    if (k.logger().enabled(dvio::LogLevel::Info))
      k.logger().log(dvio::LogLevel::Info, instanceName(),
                     "configured: >= " + std::to_string(o.min_features) + " features, >= " +
                         fmtNum(o.min_translation) + " m (" + p.get<std::string>("translation_mode") + "), >= " +
                         fmtNum(o.min_lost_ratio) + " lost since the last " + p.get<std::string>("lost_reference") +
                         ", window " + std::to_string(o.max_keyframes));
  }

  void finish(dvio::Kernel& k) override {
    const kf::KeyframeStatistics& st = policy_.statistics();
    const std::string& n = instanceName();
    k.report(n, "frames", static_cast<double>(st.frames));
    k.report(n, "keyframes", static_cast<double>(st.keyframes));
    k.report(n, "keyframe_fraction",
             st.frames ? static_cast<double>(st.keyframes) / static_cast<double>(st.frames) : 0.0);
    k.report(n, "marginalizations", static_cast<double>(st.marginalizations));
    k.report(n, "rejected_features", static_cast<double>(st.too_few_features));
    k.report(n, "rejected_translation", static_cast<double>(st.too_little_translation));
    k.report(n, "rejected_scene_change", static_cast<double>(st.too_little_scene_change));
    if (k.logger().enabled(dvio::LogLevel::Info))
      k.logger().log(dvio::LogLevel::Info, n,
                     std::to_string(st.keyframes) + " keyframes of " + std::to_string(st.frames) + " frames");
  }

  dvio::ClonePolicy* asClonePolicy() override { return &policy_; }

 private:
  kf::KeyframePolicy policy_;
};

}  // namespace

DVIO_PLUGIN_EXPORT(KeyframePlugin)
