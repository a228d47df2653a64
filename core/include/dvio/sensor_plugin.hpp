// The base of a plugin that consumes measurements: what every such plugin otherwise writes again
// (issue 25).  It carries
//   - the plugin's info (PluginInfo, given once to the constructor);
//   - its counters: each a named count that finish() reports to the run summary as
//     "<instance>.<key>", in the order the counters are declared, and the usual three of a gated
//     update (received, accepted, rejected) as one UpdateCounts;
//   - the measurement cast: as<T>(m) is the measurement as the plugin's type, or an Error naming
//     the plugin, the stream and both types (two plugins or a reader disagree on the stream's type);
//   - report() and log() with the instance name filled in.
//
//   class Altimeter final : public dvio::SensorPlugin {
//    public:
//     Altimeter() : SensorPlugin({"altimeter", "1.0.0", "altitude update", {dvio::Role::SensorUpdate}}) {}
//     void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
//       const AltitudeReading& z = as<AltitudeReading>(m);
//       ++counts_.received;
//       if (!(z.range > 0.0)) {
//         ++invalid_;
//         return;
//       }
//       ...
//       counts_.count(k.update(lin_, options_));
//     }
//    private:
//     void summarize(dvio::Kernel& k) override { report(k, "rms_residual_m", rms()); }  // after the counters
//     UpdateCounts counts_{*this};           // received, accepted, rejected
//     Counter invalid_{*this, "invalid"};
//   };
//
// Header-only, and no change to the Plugin interface (SDK ABI 5): the host still sees a Plugin.
#pragma once

#include <boost/core/demangle.hpp>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/log.hpp"
#include "dvio/measurement.hpp"
#include "dvio/plugin.hpp"

namespace dvio {

class SensorPlugin : public Plugin {
 public:
  /// A count that finish() reports as "<instance>.<key>" (in declaration order).  Declare it as a
  /// member, `Counter invalid_{*this, "invalid"};`: it registers itself with its plugin.
  class Counter {
   public:
    Counter(SensorPlugin& owner, const char* key) : key_(key) { owner.counters_.push_back(this); }
    Counter(const Counter&) = delete;
    Counter& operator=(const Counter&) = delete;
    Counter& operator++() {
      ++n_;
      return *this;
    }
    Counter& operator+=(long d) {
      n_ += d;
      return *this;
    }
    long value() const { return n_; }
    operator long() const { return n_; }  // NOLINT: a counter reads as its count
    const char* key() const { return key_; }

   private:
    const char* key_;
    long n_ = 0;
  };

  /// Counts the kernel's verdict on one update in `accepted` or `rejected`; returns res.accepted.
  static bool tally(const UpdateResult& res, Counter& accepted, Counter& rejected) {
    ++(res.accepted ? accepted : rejected);
    return res.accepted;
  }

  /// The counts of a gated update: measurements received, and the updates the kernel's gate
  /// accepted and rejected (keys "received", "accepted", "rejected" unless given).
  struct UpdateCounts {
    explicit UpdateCounts(SensorPlugin& owner, const char* received_key = "received",
                          const char* accepted_key = "accepted", const char* rejected_key = "rejected")
        : received(owner, received_key), accepted(owner, accepted_key), rejected(owner, rejected_key) {}
    /// Counts the kernel's verdict on one update; returns res.accepted.
    bool count(const UpdateResult& res) { return tally(res, accepted, rejected); }
    Counter received, accepted, rejected;
  };

  /// The gate's verdicts alone, for an update that is not one per measurement (a plugin that
  /// makes two kinds of update from one trigger, zero_velocity).
  struct GateCounts {
    GateCounts(SensorPlugin& owner, const char* accepted_key, const char* rejected_key)
        : accepted(owner, accepted_key), rejected(owner, rejected_key) {}
    bool count(const UpdateResult& res) { return tally(res, accepted, rejected); }
    Counter accepted, rejected;
  };

  explicit SensorPlugin(PluginInfo info) : info_(std::move(info)) {}
  SensorPlugin(const SensorPlugin&) = delete;
  SensorPlugin& operator=(const SensorPlugin&) = delete;

  PluginInfo info() const override { return info_; }

  /// End of the run (also after a failed one): every counter, then summarize().  Final, so that
  /// no plugin drops its counters from the summary by overriding it: override summarize().
  void finish(Kernel& k) final {
    for (const Counter* c : counters_) k.report(instanceName(), c->key(), static_cast<double>(c->value()));
    summarize(k);
  }

  /// The counters, in declaration order (for tests and the plugin's own log lines).
  const std::vector<const Counter*>& counters() const { return counters_; }

 protected:
  /// What finish() reports after the counters: estimates, ratios, a last warning.
  virtual void summarize(Kernel& k) { (void)k; }

  /// `m` as the plugin's measurement type T (or a class derived from it).  Another class on a
  /// subscribed stream is a setup error, not a measurement to skip: two plugins define the stream
  /// with different classes, or a reader makes the wrong one.
  template <class T>
  const T& as(const Measurement& m) const {
    if (const auto* t = dynamic_cast<const T*>(&m)) return *t;
    throw Error("plugin '" + instanceName() + "' (" + info_.name + ") expects a " +
                boost::core::demangle(typeid(T).name()) + " on stream '" + m.type + "' but received a " +
                boost::core::demangle(typeid(m).name()) +
                "; two plugins define the stream with different classes, or its reader makes the wrong one");
  }

  /// k.report under this instance's name.
  void report(Kernel& k, const std::string& key, double value) const { k.report(instanceName(), key, value); }
  /// A log line under this instance's name, when the logger's level lets it through.
  void log(Kernel& k, LogLevel level, const std::string& msg) const {
    if (k.logger().enabled(level)) k.logger().log(level, instanceName(), msg);
  }

 private:
  PluginInfo info_;
  std::vector<const Counter*> counters_;
};

}  // namespace dvio
