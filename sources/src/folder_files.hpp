// What the dataset folder's reader (folder.cpp), writer (folder_writer.cpp) and meta.yaml
// (meta.cpp) share: the standard files and writing one whole file.
#pragma once

#include <fmt/format.h>

#include <string>

#include "dvio/measurement.hpp"

namespace dvio::folder {

/// The standard stream files besides imu.csv (docs/dataset.md), with the stream each holds.
struct StandardFile {
  const char* file;
  const std::string* type;
};
inline const StandardFile kStandardFiles[] = {{"dvl.csv", &mtype::kDvl},
                                              {"dvl_beams.csv", &mtype::kDvlBeams},
                                              {"pressure.csv", &mtype::kPressure},
                                              {"camera.csv", &mtype::kCamera},
                                              {"features.csv", &mtype::kFeatures}};

/// Writes `buf` as the whole file at `path`; InputError naming it when that fails.
void writeFile(const std::string& path, const fmt::memory_buffer& buf);

}  // namespace dvio::folder
