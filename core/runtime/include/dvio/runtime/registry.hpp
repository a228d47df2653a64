// A registry of run-time entries (source kinds, dataset-folder files): thread-safe, in the order
// of registration, an entry registered again under the same key replaced in its place.
#pragma once

#include <algorithm>
#include <mutex>
#include <vector>

namespace dvio {

template <class T>
class Registry {
 public:
  /// Adds `entry`, or replaces the entry for which `same(existing)` holds.
  template <class Same>
  void put(const T& entry, Same same) {
    std::lock_guard<std::mutex> lk(m_);
    const auto it = std::find_if(entries_.begin(), entries_.end(), same);
    if (it != entries_.end())
      *it = entry;
    else
      entries_.push_back(entry);
  }
  /// A copy of the entries, to use without holding the lock (an entry may be registered meanwhile).
  std::vector<T> entries() const {
    std::lock_guard<std::mutex> lk(m_);
    return entries_;
  }

 private:
  mutable std::mutex m_;
  std::vector<T> entries_;
};

/// The registry of entries of type T, built on first use (whatever the order of static
/// initialization across libraries).  Each entry type is registered by one library.
template <class T>
Registry<T>& registryOf() {
  static Registry<T> r;
  return r;
}

}  // namespace dvio
