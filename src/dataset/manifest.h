// Internal to src/dataset: manifest.json to and from DatasetSpec (docs/dataset-format.md).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace lf::detail {

inline constexpr const char* kManifestFormat = "lightfield-serve dataset";
inline constexpr int kManifestVersion = 1;

struct Manifest {
  DatasetSpec spec;
  // A part of a larger dataset (docs/dataset-format.md, "Parts"): the cameras its pack holds and
  // the whole's version; cameras = {0, U*V} and no version for a whole dataset.
  bool is_part = false;
  CameraRange part_cameras;
  std::string whole_version;
  std::uint64_t pack_bytes = 0;
  std::vector<std::uint32_t> image_crcs;   // by camera index
  std::vector<std::uint64_t> image_bytes;  // stored bytes of each image
  // With spec.depth: depth.pack's size, each camera's depth tiles' CRC-32 and stored bytes.
  std::uint64_t depth_pack_bytes = 0;
  std::vector<std::uint32_t> depth_crcs;
  std::vector<std::uint64_t> depth_bytes;
  // With spec.depth: the disparities the maps hold (the whole's, for a part).
  DisparityRange depth_disparities;
};

nlohmann::json to_json(const Manifest& manifest);
// Throws lf::Error("<field>: <what is wrong>"); the caller prefixes the file.
Manifest parse_manifest(const std::string& text);

}  // namespace lf::detail
