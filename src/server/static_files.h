// Internal to src/server: the browser viewer's files (web/), read once at start-up and served
// from memory. Only files found under the root then are ever served: a request names an entry of
// this table, never a path on disk.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>

namespace lf::server {

struct StaticFile {
  std::string body;
  std::string content_type;
  std::string etag;  // strong: "<crc32>-<size>", quoted
};

class StaticFiles {
 public:
  StaticFiles() = default;
  // Every regular file under `root`, by its path from the root ("/index.html"). Throws lf::Error
  // if `root` is not a readable directory.
  static StaticFiles load(const std::filesystem::path& root);

  const StaticFile* find(std::string_view path) const;
  std::size_t count() const { return files_.size(); }
  std::size_t bytes() const;

 private:
  std::map<std::string, StaticFile, std::less<>> files_;
};

// The Content-Type a file is served with, by its extension.
std::string content_type_of(const std::filesystem::path& path);

}  // namespace lf::server
