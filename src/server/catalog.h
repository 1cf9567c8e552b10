// Internal to src/server: the datasets a server serves, opened once at start-up, immutable and
// shared by every loop.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace lf::server {

// One part of a dataset split over servers, as the partition map says (partition_map.h): its
// cameras and the servers ("host:port") that hold them.
struct HolderRange {
  CameraRange cameras;
  std::vector<std::string> servers;
};

struct CatalogEntry {
  std::string name;
  std::unique_ptr<Dataset> dataset;
  // The dataset's parts in camera order, from the partition map; empty when the map has no entry
  // for it (then the dataset is whole, and this server holds every camera).
  std::vector<HolderRange> holders;
};

class Catalog {
 public:
  void add(std::string name, std::unique_ptr<Dataset> dataset) {
    entries_.push_back({std::move(name), std::move(dataset), {}});
  }
  // The index of a dataset by name, or -1.
  int find(const std::string& name) const {
    for (std::size_t i = 0; i < entries_.size(); ++i) {
      if (entries_[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }
  const CatalogEntry& at(int index) const { return entries_[static_cast<std::size_t>(index)]; }
  void set_holders(int index, std::vector<HolderRange> holders) {
    entries_[static_cast<std::size_t>(index)].holders = std::move(holders);
  }
  const std::vector<CatalogEntry>& entries() const { return entries_; }

 private:
  std::vector<CatalogEntry> entries_;
};

}  // namespace lf::server
