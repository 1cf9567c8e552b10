#include "server/static_files.h"

#include <fmt/format.h>

#include <algorithm>

#include "common/crc32.h"
#include "common/error.h"
#include "common/file_io.h"

namespace lf::server {

namespace fs = std::filesystem;

std::string content_type_of(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  // ES modules must be served as JavaScript, or browsers refuse to run them.
  static const std::map<std::string, std::string, std::less<>> kTypes = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".csv", "text/csv; charset=utf-8"},
      {".txt", "text/plain; charset=utf-8"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".ico", "image/x-icon"},
      {".wasm", "application/wasm"},
  };
  const auto it = kTypes.find(extension);
  return it != kTypes.end() ? it->second : "application/octet-stream";
}

StaticFiles StaticFiles::load(const fs::path& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    throw Error("the viewer's files: " + root.string() + " is not a directory");
  }
  StaticFiles files;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    const std::vector<std::uint8_t> bytes = read_file(it->path());
    StaticFile file;
    file.body.assign(bytes.begin(), bytes.end());
    file.content_type = content_type_of(it->path());
    file.etag = fmt::format("\"{:08x}-{}\"", crc32(bytes), bytes.size());
    files.files_.emplace("/" + fs::relative(it->path(), root).generic_string(), std::move(file));
  }
  if (ec) throw Error("the viewer's files: cannot read " + root.string() + ": " + ec.message());
  return files;
}

const StaticFile* StaticFiles::find(std::string_view path) const {
  const auto it = files_.find(path);
  return it != files_.end() ? &it->second : nullptr;
}

std::size_t StaticFiles::bytes() const {
  std::size_t total = 0;
  for (const auto& [path, file] : files_) total += file.body.size();
  return total;
}

}  // namespace lf::server
