// Internal to src/server: the partition map of `lfserver --partition-map FILE`, which servers hold
// which camera ranges of the datasets split over several (docs/operations.md, "Partitioning a
// dataset over servers"):
//
//   {"datasets": {"NAME": [{"cameras": [0, 145], "servers": ["10.0.0.1:7700"]},
//                          {"cameras": [145, 289], "servers": ["10.0.0.2:7700", ...]}]}}
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "server/catalog.h"

namespace lf::server {

// Dataset name -> its parts in camera order.
using PartitionMap = std::map<std::string, std::vector<HolderRange>>;

// Reads and checks a map: known fields only, each dataset's ranges following each other from
// camera 0 without gaps or overlaps, at least one "host:port" server per part. Throws lf::Error
// "FILE: FIELD: what is wrong".
PartitionMap load_partition_map(const std::filesystem::path& file);

// Gives each served dataset its map entry (CatalogEntry::holders), checking that the ranges end
// at the dataset's last camera and that a served part is one of them; a part with no map entry
// (or no map: `file` empty) is an error saying a map is needed. Throws lf::Error naming the file.
void apply_partition_map(const PartitionMap& map, const std::filesystem::path& file,
                         Catalog& catalog);

// What a request for a camera this server does not hold is told: "dataset NAME: camera (J, K) is
// held by HOST:PORT, ...".
std::string not_held_message(const CatalogEntry& entry, int camera);
// Why a RENDER cannot be served by a server holding only a part: "renders need the whole dataset:
// this server holds cameras F..L of NAME".
std::string render_not_held_message(const CatalogEntry& entry);

}  // namespace lf::server
