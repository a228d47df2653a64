// The dataset folder (PRODUCT.md §5, docs/dataset.md): meta.yaml and one CSV file per stream, the
// native recording format, as a source like the others of sources/ (EuRoC folders, bags): reader,
// writer and the meta.yaml they share.  The names are dvio's (not dvio::sources') because the folder
// is what apps, benchmarks and tests exchange data in.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/kernel.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio {

/// meta.yaml <-> DatasetMeta.  Unknown keys and wrong types are InputErrors with file and line.
DatasetMeta readMeta(const std::string& path);
void writeMeta(const std::string& path, const DatasetMeta& meta);
/// The same for a text (a bag's /dvio/meta); errors name `origin`.
DatasetMeta parseMeta(const std::string& text, const std::string& origin);
std::string metaYaml(const DatasetMeta& meta);

/// The dataset folder as a streaming source: meta.yaml is read now, every stream file lazily, row
/// by row (imu.csv is required; a missing one is an error when the IMU is opened).
SourcePtr directorySource(const std::string& dir);

/// The folder's entry in the source registry (name "dataset folder"): it takes any existing folder,
/// so it is registered after the kinds that recognise a folder by its content (EuRoC's mav0/);
/// dvio::sources::registerRecordingSources() registers it with the others.
SourceKind folderSourceKind();

/// A file of a dataset folder read by code outside the folder reader (`dvl_a50.jsonl`, the Water
/// Linked DVL log), providing one or more streams.  A stream provided by two files present in one
/// folder is an error naming both.
struct FolderStream {
  std::string file;                ///< e.g. "dvl_a50.jsonl"
  std::vector<std::string> types;  ///< streams it provides, e.g. {"dvl", "dvl_beams"}
  std::string format;              ///< for `dvio info`, e.g. "Water Linked JSON lines"
  /// `note` takes one sentence (no final full stop) about what the reader left out of a damaged
  /// file (a last line cut off while being written); the folder's Source::warnings() lists it.
  std::function<StreamReaderPtr(const std::string& path, const DatasetMeta& meta, const std::string& type,
                                const std::function<void(const std::string&)>& note)>
      open;
};
void registerFolderStream(const FolderStream& stream);

/// Reads every stream of the folder into memory (directorySource + readAll) plus the files of
/// `extra_readers` (plugin-defined measurement types).
Dataset readDatasetDirectory(const std::string& dir, const std::vector<MeasurementReader>& extra_readers = {});
/// The calibration of every sensor whose data are present must have been given in the description
/// (DatasetMeta::given): extrinsics of the DVL (dvl, dvl_beams), of the pressure sensor (pressure:
/// imu_T_dvl and dvl_T_pressure) and of the camera with its intrinsics (camera, features).  A
/// missing one is an InputError naming `meta_file` (and its line when the section exists).
void requireCalibration(const Dataset& ds, const std::string& meta_file);
/// The same check on a source's meta.yaml, with `has(type)` telling whether stream `type` holds data.
void requireCalibration(const DatasetMeta& meta, const std::function<bool(const std::string&)>& has,
                        const std::string& meta_file);

/// Writes meta.yaml and the CSV files of `ds` (camera images are the writer's business: camera.csv
/// lists CameraFrame::path as given).  Streams of types the format does not define are not written;
/// standard files (dvl.csv, camera.csv, ...) left in `dir` by an earlier write and absent from
/// `ds` are removed, so the folder holds exactly `ds`.
void writeDatasetDirectory(const Dataset& ds, const std::string& dir);

struct DatasetWriteOptions {
  /// Also save every CameraFrame that has a path: CameraFrame::image() as PNG at dir/path
  /// (what `dvio sim --camera render` uses; the frames are rendered lazily, one at a time).
  bool write_images = false;
  int jobs = 1;                           ///< threads rendering and saving images
  /// zlib level of the PNG images, 0 (stored: about twice the size of level 3, but ~10x faster to
  /// decode; what the image benchmark uses, docs/performance.md) to 9.
  int png_compression = 3;
  std::function<void(double)> progress;   ///< fraction of the images written (0..1)
};
void writeDatasetDirectory(const Dataset& ds, const std::string& dir, const DatasetWriteOptions& options);

}  // namespace dvio
