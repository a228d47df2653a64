// The one merge of the measurement streams, for the initialization and the run loop alike.
//
// The time rule (the only one): a measurement is due at its subscriber's processing time,
// Plugin::processingTime(m) — its stamp plus what the plugin knows of the sensor's clock (an
// estimated DVL or camera time offset).  Streams are merged in due-time order (ties: the
// subscription made first); the kernel propagates the state to the due time and hands the
// measurement over; an IMU sample at the due time comes before the measurement.  Before issue 25
// the initialization merged by stamp and the loop by processing time, so with an estimated time
// offset the two phases ordered the same data differently.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dvio/gap_detector.hpp"
#include "dvio/measurement.hpp"
#include "dvio/plugin.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio {

/// One plugin's view of one stream: its own reader and a bounded look-ahead (the first
/// measurements, for the gap threshold; later one at a time).
struct Subscription {
  Plugin* plugin = nullptr;
  std::string type;
  StreamReaderPtr reader;
  std::deque<std::pair<MeasurementPtr, Origin>> ahead;
  bool ended = false;
  GapDetector gaps{1.0};  ///< the dropout watch (threshold from the stream's rate, StreamMerger::open)
  bool warned_late = false;

  /// The next measurement (nullptr at the end of the stream).
  const MeasurementPtr* head();
  /// Reads one more measurement into the look-ahead; false at the end.
  bool pull();
  MeasurementPtr pop();
  /// Closes the stream (what is left unread is not delivered).
  void finish();
  /// When the head is due (the time rule above); call only with a head.
  double headDue() { return plugin->processingTime(**head()); }
  /// "<instance>/<type>", the key of RunSummary::streams.
  std::string key() const { return plugin->instanceName() + "/" + type; }
};

class StreamMerger {
 public:
  /// How many measurements of each stream are read ahead at open, for the dropout threshold.
  static constexpr size_t kLookAhead = 50;

  /// Adds a subscription, reads its first kLookAhead measurements and sets its dropout threshold
  /// from them (GapRule of the stream's period: 10 periods, at least 1 s).
  void open(Plugin& plugin, const std::string& type, StreamReaderPtr reader);
  void clear() { subs_.clear(); }

  std::vector<Subscription>& subscriptions() { return subs_; }
  const std::vector<Subscription>& subscriptions() const { return subs_; }

  /// The subscription whose head is due first, `due` its due time; nullptr when every stream
  /// (of `only`, when given: the initializer's during the initialization) has ended.
  Subscription* next(double& due, const Plugin* only = nullptr);

  /// Whether any stream of `plugin` has a measurement at all.
  bool anyFor(const Plugin& plugin) const;

 private:
  std::vector<Subscription> subs_;
};

}  // namespace dvio
