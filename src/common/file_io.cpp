#include "common/file_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>

#include "common/error.h"

namespace lf {
namespace fs = std::filesystem;

namespace {

std::string errno_text() {
  return std::strerror(errno);
}

std::string unique_suffix() {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  return std::to_string(::getpid()) + "-" + std::to_string(rng() % 1000000000);
}

void write_all(int fd, const std::uint8_t* data, std::size_t size, const fs::path& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error("cannot write " + path.string() + ": " + errno_text());
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

}  // namespace

std::vector<std::uint8_t> read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open " + path.string() + ": " + errno_text());
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size < 0) throw Error("cannot read " + path.string());
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (!in) throw Error("cannot read " + path.string() + ": short read");
  return bytes;
}

std::string read_text_file(const fs::path& path) {
  const auto bytes = read_file(path);
  return std::string(bytes.begin(), bytes.end());
}

void sync_path(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error("cannot open " + path.string() + " to sync: " + errno_text());
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw Error("cannot sync " + path.string() + ": " + errno_text());
}

void write_file_atomic(const fs::path& path, std::span<const std::uint8_t> bytes) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::path temp = dir / ("." + path.filename().string() + ".tmp-" + unique_suffix());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw Error("cannot create " + temp.string() + ": " + errno_text());
  try {
    write_all(fd, bytes.data(), bytes.size(), temp);
    if (::fsync(fd) != 0) throw Error("cannot sync " + temp.string() + ": " + errno_text());
  } catch (...) {
    ::close(fd);
    ::unlink(temp.c_str());
    throw;
  }
  ::close(fd);
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(temp.c_str());
    throw Error("cannot rename " + temp.string() + " to " + path.string() + ": " + why);
  }
}

void write_file_atomic(const fs::path& path, std::string_view text) {
  write_file_atomic(path,
                    std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

AtomicDirectory::AtomicDirectory(fs::path destination, bool replace)
    : destination_(std::move(destination)), replace_(replace) {
  if (destination_.filename().empty()) destination_ = destination_.parent_path();
  if (fs::exists(destination_) && !replace_) {
    throw Error(destination_.string() + " already exists (use --force to replace it)");
  }
  const fs::path parent = destination_.has_parent_path() ? destination_.parent_path() : ".";
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw Error("cannot create " + parent.string() + ": " + ec.message());
  staging_ = parent / ("." + destination_.filename().string() + ".partial-" + unique_suffix());
  fs::create_directory(staging_, ec);
  if (ec) throw Error("cannot create " + staging_.string() + ": " + ec.message());
}

AtomicDirectory::~AtomicDirectory() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove_all(staging_, ignored);
}

void AtomicDirectory::commit() {
  for (const auto& entry : fs::directory_iterator(staging_)) {
    if (entry.is_regular_file()) sync_path(entry.path());
  }
  sync_path(staging_);
  std::error_code ec;
  fs::path old;
  if (fs::exists(destination_)) {
    // Move the old tree aside first: rename() cannot replace a non-empty directory.
    old = destination_.parent_path() /
          ("." + destination_.filename().string() + ".old-" + unique_suffix());
    fs::rename(destination_, old, ec);
    if (ec) throw Error("cannot move old " + destination_.string() + " aside: " + ec.message());
  }
  fs::rename(staging_, destination_, ec);
  if (ec)
    throw Error("cannot rename " + staging_.string() + " to " + destination_.string() + ": " +
                ec.message());
  committed_ = true;
  const fs::path parent = destination_.has_parent_path() ? destination_.parent_path() : ".";
  sync_path(parent);
  if (!old.empty()) fs::remove_all(old, ec);
}

}  // namespace lf
