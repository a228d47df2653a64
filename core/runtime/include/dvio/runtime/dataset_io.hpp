// Dataset directory format (PRODUCT.md §5, docs/dataset.md): reader and writer, and the registry
// of in-process sources (`synthetic:icewater?seed=1&duration=60&camera=features`).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/kernel.hpp"

namespace dvio {

/// meta.yaml <-> DatasetMeta.  Unknown keys and wrong types are InputErrors with file and line.
DatasetMeta readMeta(const std::string& path);
void writeMeta(const std::string& path, const DatasetMeta& meta);

/// Reads every standard file present in `dir` (imu.csv is required) plus the files of
/// `extra_readers` (plugin-defined measurement types).
Dataset readDatasetDirectory(const std::string& dir, const std::vector<MeasurementReader>& extra_readers = {});

/// Writes meta.yaml and the CSV files of `ds` (camera images are the writer's business: camera.csv
/// lists CameraFrame::path as given).
void writeDatasetDirectory(const Dataset& ds, const std::string& dir);

/// In-process dataset sources, keyed by URI scheme ("synthetic").  The query is the part after '?'.
using DatasetGenerator =
    std::function<Dataset(const std::string& what, const std::map<std::string, std::string>& query)>;
void registerDatasetScheme(const std::string& scheme, DatasetGenerator generator);

/// Opens a dataset directory or a registered `scheme:what?k=v&...` URI.
Dataset openDataset(const std::string& uri_or_dir, const std::vector<MeasurementReader>& extra_readers = {});

}  // namespace dvio
