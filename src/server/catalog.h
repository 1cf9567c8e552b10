// Internal to src/server: the datasets a server serves, opened once at start-up, immutable and
// shared by every loop.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace lf::server {

struct CatalogEntry {
  std::string name;
  std::unique_ptr<Dataset> dataset;
};

class Catalog {
 public:
  void add(std::string name, std::unique_ptr<Dataset> dataset) {
    entries_.push_back({std::move(name), std::move(dataset)});
  }
  // The index of a dataset by name, or -1.
  int find(const std::string& name) const {
    for (std::size_t i = 0; i < entries_.size(); ++i) {
      if (entries_[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }
  const CatalogEntry& at(int index) const { return entries_[static_cast<std::size_t>(index)]; }
  const std::vector<CatalogEntry>& entries() const { return entries_; }

 private:
  std::vector<CatalogEntry> entries_;
};

}  // namespace lf::server
