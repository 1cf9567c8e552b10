// Whole-file reads and atomic writes. A file written here is complete or absent: it is written
// under a temporary name in the same directory, flushed to disk, then renamed into place.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lf {

std::vector<std::uint8_t> read_file(const std::filesystem::path& path);
std::string read_text_file(const std::filesystem::path& path);

void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void write_file_atomic(const std::filesystem::path& path, std::string_view text);

// A directory built under a temporary name beside its destination and renamed into place by
// commit(); destroyed without commit() (an error, an interrupt), it removes its temporary tree, so
// a half-written directory never appears under the final name.
class AtomicDirectory {
 public:
  // Refuses an existing destination unless `replace` is set.
  AtomicDirectory(std::filesystem::path destination, bool replace);
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  const std::filesystem::path& staging() const { return staging_; }
  const std::filesystem::path& destination() const { return destination_; }
  void commit();

 private:
  std::filesystem::path destination_;
  std::filesystem::path staging_;
  bool replace_;
  bool committed_ = false;
};

// Flushes a file's data (or a directory's entries) to disk.
void sync_path(const std::filesystem::path& path);

}  // namespace lf
