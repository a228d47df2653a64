#include "dvio/runtime/stream_merger.hpp"

#include "dvio/runtime/time_sanity.hpp"

namespace dvio {

const MeasurementPtr* Subscription::head() {
  if (ahead.empty() && !ended) pull();
  return ahead.empty() ? nullptr : &ahead.front().first;
}

bool Subscription::pull() {
  if (ended || !reader) return ended = true, false;
  MeasurementPtr m = reader->next();
  if (!m) return ended = true, false;
  ahead.emplace_back(std::move(m), reader->origin());
  return true;
}

MeasurementPtr Subscription::pop() {
  MeasurementPtr m = std::move(ahead.front().first);
  ahead.pop_front();
  return m;
}

void Subscription::finish() {
  ahead.clear();
  reader.reset();
  ended = true;
}

void StreamMerger::open(Plugin& plugin, const std::string& type, StreamReaderPtr reader) {
  Subscription s;
  s.plugin = &plugin;
  s.type = type;
  s.reader = std::move(reader);
  while (s.ahead.size() < kLookAhead && s.pull()) {
  }
  // A silence longer than 10 nominal periods (at least 1 s) is reported as a dropout.
  if (s.ahead.size() > 2) {
    std::vector<double> dts;
    for (size_t i = 1; i < s.ahead.size(); ++i) dts.push_back(s.ahead[i].first->t - s.ahead[i - 1].first->t);
    s.gaps.setThreshold(silenceThreshold(dts));
  }
  subs_.push_back(std::move(s));
}

Subscription* StreamMerger::next(double& due, const Plugin* only) {
  Subscription* next = nullptr;
  for (auto& s : subs_) {
    if ((only && s.plugin != only) || !s.head()) continue;
    const double t = s.headDue();
    if (!next || t < due) {
      next = &s;
      due = t;
    }
  }
  return next;
}

bool StreamMerger::anyFor(const Plugin& plugin) const {
  for (const auto& s : subs_)
    if (s.plugin == &plugin && !s.ahead.empty()) return true;
  return false;
}

}  // namespace dvio
