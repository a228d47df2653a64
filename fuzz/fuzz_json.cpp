// libFuzzer target: the Water Linked DVL JSON-lines reader (sources/src/waterlinked_json.cpp) on
// arbitrary bytes, as both of the streams it feeds (dvl velocities, dvl_beams ranges), strict and
// skipping bad lines.  Besides "only dvio::Error", the reader's promises are checked: stamps are
// finite and strictly increasing, a valid velocity and its covariance are finite, a range is NaN
// (no return) or positive.
#include <cmath>

#include "dvio/sources/sources.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path =
      dvio::fuzz::writeFile("dvl_a50.jsonl", std::string(reinterpret_cast<const char*>(data), size));
  // The origin of the unit test's log (2021-11-29): stamps near it give small times, others large.
  const std::int64_t origin = 1638191471000000000LL;
  for (const std::string& type : {dvio::mtype::kDvl, dvio::mtype::kDvlBeams}) {
    for (const bool skip : {false, true}) {
      dvio::fuzz::expectOnlyDvioErrors([&] {
        dvio::sources::JsonLogOptions o;
        o.skip_bad_lines = skip;
        dvio::sources::JsonLogStats st;
        dvio::StreamReaderPtr r = dvio::sources::openWaterLinkedJson(path, type, origin, o, &st);
        double prev = -INFINITY;
        long n = 0;
        // Bounded: each next() consumes at least one line of a finite file.
        while (dvio::MeasurementPtr m = r->next()) {
          ++n;
          if (!std::isfinite(m->t) || !(m->t > prev)) std::abort();
          prev = m->t;
          if (const auto* v = dynamic_cast<const dvio::DvlVelocity*>(m.get())) {
            if (v->valid && (!v->v.allFinite() || !v->cov.allFinite())) std::abort();
          } else if (const auto* b = dynamic_cast<const dvio::DvlBeamRanges*>(m.get())) {
            for (double x : b->range)
              if (!std::isnan(x) && !(x > 0.0 && std::isfinite(x))) std::abort();
          } else {
            std::abort();  // the reader makes no other measurement
          }
        }
        if (st.reports != n) std::abort();
        if (st.invalid > st.reports) std::abort();
      });
    }
  }
  return 0;
}
