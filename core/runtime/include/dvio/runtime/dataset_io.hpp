// In-process dataset sources (`synthetic:icewater?seed=1&duration=60&camera=features`), registered
// with the one source registry (source.hpp), and reading a whole source into memory.  The dataset
// folder format itself (meta.yaml and the CSV files, docs/dataset.md) is a recording format like
// the others and lives in sources/ (dvio/sources/folder.hpp).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/kernel.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio {

/// `scheme:what?k=v&k2=v2` split into its parts (values percent-decoded).  InputError for a
/// missing scheme (uriScheme) or a malformed query (missing '=', a key given twice).
struct DatasetUri {
  std::string scheme, what;
  std::map<std::string, std::string> query;
};
DatasetUri parseDatasetUri(const std::string& uri);

/// An in-process dataset source, keyed by URI scheme ("synthetic"): registered as a SourceKind of
/// that scheme whose open() runs the generator on the URI's `what` and query.
using DatasetGenerator =
    std::function<Dataset(const std::string& what, const std::map<std::string, std::string>& query)>;
void registerDatasetScheme(const std::string& scheme, DatasetGenerator generator);

/// Reads a whole source (openSource: a dataset folder, a recording, a scheme URI) into memory.
Dataset openDataset(const std::string& uri_or_dir, const std::vector<MeasurementReader>& extra_readers = {});

}  // namespace dvio
