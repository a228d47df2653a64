// Water Linked DVL (A50, A125) logs: one JSON object a line, as logged from the DVL's TCP port
// (Water Linked DVL protocol 2.x, "velocity report": vx, vy, vz, covariance, velocity_valid,
// transducers[] with id, distance and beam_valid, time_of_validity in µs since 1970).
#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "dvio/error.hpp"
#include "dvio/sources/sources.hpp"

namespace dvio::sources {

namespace {

using json = nlohmann::json;

class WaterLinkedJsonReader final : public StreamReader {
 public:
  WaterLinkedJsonReader(const std::string& path, const std::string& type, std::int64_t origin_ns,
                        const JsonLogOptions& opt, JsonLogStats* stats)
      : file_(std::make_shared<const std::string>(path)), in_(path), beams_(type == mtype::kDvlBeams),
        origin_ns_(origin_ns), opt_(opt), stats_(stats ? stats : &own_) {
    if (type != mtype::kDvl && type != mtype::kDvlBeams)
      throw Error(fmt::format("{}: a Water Linked log has no '{}' stream", path, type));
    if (!in_) throw InputError(path + ": cannot open the file.");
  }

  MeasurementPtr next() override {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      const bool unterminated = in_.eof();  // getline met the end of the file before an end of line
      const bool last = in_.peek() == std::char_traits<char>::eof();
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (line.empty()) continue;
      json j = json::parse(line, nullptr, false);
      if (j.is_discarded()) {
        // A log cut off while being written ends in half a line: say so.
        const bool truncated = last && line.front() == '{';
        if (truncated && unterminated) {
          // Being written when the log was cut off: the log is read up to the line before.
          if (opt_.note)
            opt_.note(fmt::format("{}:{}: the last line has no end of line and is not a whole JSON object: the log "
                                  "was cut off while being written; it is read up to the line before",
                                  *file_, line_no_));
          return nullptr;
        }
        bad(truncated ? "is cut off (the log ends in the middle of a JSON object)" : "is not JSON");
        continue;
      }
      if (!j.is_object()) {
        bad("is not a JSON object");
        continue;
      }
      const auto type = j.find("type");
      if (type == j.end() || !type->is_string()) {
        bad("has no 'type' field (expected a report of the DVL protocol)");
        continue;
      }
      if (*type != "velocity") {
        ++stats_->other_reports;  // dead reckoning, responses: not a measurement
        continue;
      }
      return report(j);
    }
    return nullptr;
  }
  Origin origin() const override { return Origin{file_, line_no_}; }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(fmt::format("{}:{}: {}.", *file_, line_no_, what));
  }
  void bad(const std::string& what) {
    if (opt_.skip_bad_lines) {
      ++stats_->skipped_lines;
      return;
    }
    fail(fmt::format("the line {} (extra: {{dvl_a50.skip_bad_lines: true}} in meta.yaml skips such lines)", what));
  }
  double num(const json& j, const char* key) const {
    const auto it = j.find(key);
    if (it == j.end()) fail(fmt::format("field '{}' is missing from the velocity report", key));
    if (!it->is_number()) fail(fmt::format("field '{}' should be a number", key));
    return it->get<double>();
  }
  bool flag(const json& j, const char* key) const {
    const auto it = j.find(key);
    if (it == j.end()) fail(fmt::format("field '{}' is missing from the velocity report", key));
    if (!it->is_boolean()) fail(fmt::format("field '{}' should be true or false", key));
    return it->get<bool>();
  }

  MeasurementPtr report(const json& j) {
    const auto tov = j.find("time_of_validity");
    if (tov == j.end() || !tov->is_number_integer())
      fail("field 'time_of_validity' (µs since 1970) is missing or not an integer");
    // In ns relative to the origin without overflow (fuzz_json: a stamp of -9e15 µs was undefined
    // behaviour): 1970 .. 2262, the span of int64 nanoseconds.
    const std::int64_t us = tov->get<std::int64_t>();
    std::int64_t rel = 0;
    if (us < 0 || us > std::numeric_limits<std::int64_t>::max() / 1000 || __builtin_sub_overflow(us * 1000, origin_ns_, &rel))
      fail(fmt::format("field 'time_of_validity' is {} µs, outside 1970 .. 2262 (µs since 1970)", us));
    const double t = static_cast<double>(rel) / 1e9;
    if (have_prev_ && t <= prev_t_)
      fail(fmt::format("field 'time_of_validity' must increase ({} µs after {} µs)", tov->get<std::int64_t>(),
                       prev_us_));
    prev_t_ = t;
    prev_us_ = tov->get<std::int64_t>();
    have_prev_ = true;
    ++stats_->reports;
    if (beams_) {
      std::array<double, 4> r;
      r.fill(std::numeric_limits<double>::quiet_NaN());
      const auto tr = j.find("transducers");
      if (tr == j.end() || !tr->is_array()) fail("field 'transducers' is missing or not a list");
      for (const json& b : *tr) {
        const double id = num(b, "id");
        if (!(id >= 0 && id <= 3 && id == std::floor(id))) fail(fmt::format("transducer id {} is not 0..3", id));
        const double d = num(b, "distance");
        if (flag(b, "beam_valid") && std::isfinite(d) && d > 0.0) r[static_cast<size_t>(id)] = d;
      }
      return std::make_shared<DvlBeamRanges>(t, r);
    }
    const bool valid = flag(j, "velocity_valid");
    if (!valid) ++stats_->invalid;
    const Vec3 v(num(j, "vx"), num(j, "vy"), num(j, "vz"));
    Mat3 cov = Mat3::Zero();
    const auto c = j.find("covariance");
    if (c != j.end() && !c->is_null()) {
      if (!c->is_array() || c->size() != 3) fail("field 'covariance' should be a 3x3 list of lists");
      for (int r = 0; r < 3; ++r) {
        const json& row = (*c)[static_cast<size_t>(r)];
        if (!row.is_array() || row.size() != 3) fail("field 'covariance' should be a 3x3 list of lists");
        for (int k = 0; k < 3; ++k) {
          if (!row[static_cast<size_t>(k)].is_number()) fail("field 'covariance' should hold numbers");
          cov(r, k) = row[static_cast<size_t>(k)].get<double>();
        }
      }
    }
    if (valid && (!v.allFinite() || !cov.allFinite())) fail("a valid velocity report holds a non-finite number");
    return std::make_shared<DvlVelocity>(t, v, valid, cov);
  }

  std::shared_ptr<const std::string> file_;
  std::ifstream in_;
  bool beams_;
  std::int64_t origin_ns_;
  JsonLogOptions opt_;
  JsonLogStats own_;
  JsonLogStats* stats_;
  long line_no_ = 0;
  double prev_t_ = 0.0;
  std::int64_t prev_us_ = 0;
  bool have_prev_ = false;
};

}  // namespace

StreamReaderPtr openWaterLinkedJson(const std::string& path, const std::string& type, std::int64_t origin_ns,
                                    const JsonLogOptions& options, JsonLogStats* stats) {
  return std::make_unique<WaterLinkedJsonReader>(path, type, origin_ns, options, stats);
}

}  // namespace dvio::sources
