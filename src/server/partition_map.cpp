#include "server/partition_map.h"

#include <charconv>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/file_io.h"

namespace lf::server {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A "host:port" with a non-empty host and a port 1..65535, or why not.
std::string server_problem(const std::string& server) {
  const std::size_t colon = server.rfind(':');
  if (colon == std::string::npos || colon == 0) return "is not host:port";
  int port = 0;
  const char* begin = server.data() + colon + 1;
  const char* end = server.data() + server.size();
  const auto [ptr, ec] = std::from_chars(begin, end, port);
  if (begin == end || ec != std::errc() || ptr != end || port < 1 || port > 65535)
    return "has no port 1..65535 after its ':'";
  return {};
}

std::string range_text(CameraRange r) {
  return "[" + std::to_string(r.first) + ", " + std::to_string(r.end) + ")";
}

}  // namespace

PartitionMap load_partition_map(const fs::path& file) {
  const auto fail = [&](const std::string& field, const std::string& what) -> Error {
    return Error(file.string() + ": " + field + ": " + what);
  };
  json root;
  try {
    root = json::parse(read_text_file(file));
  } catch (const json::parse_error& e) {
    throw Error(file.string() + ": is not valid JSON (" + e.what() + ")");
  }
  if (!root.is_object()) throw Error(file.string() + ": must be a JSON object");
  for (const auto& [key, value] : root.items()) {
    if (key != "datasets") throw fail(key, "is not a known field (the map has \"datasets\")");
  }
  const auto datasets = root.find("datasets");
  if (datasets == root.end()) throw fail("datasets", "is missing");
  if (!datasets->is_object()) throw fail("datasets", "must be an object of dataset names");

  PartitionMap map;
  for (const auto& [name, parts] : datasets->items()) {
    const std::string field = "datasets." + name;
    if (!parts.is_array() || parts.empty()) throw fail(field, "must be a non-empty array of parts");
    std::vector<HolderRange>& ranges = map[name];
    int next = 0;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const std::string at = field + "[" + std::to_string(i) + "]";
      const json& part = parts[i];
      if (!part.is_object()) throw fail(at, "must be an object with cameras and servers");
      for (const auto& [key, value] : part.items()) {
        if (key != "cameras" && key != "servers")
          throw fail(at + "." + key, "is not a known field");
      }
      const auto cameras = part.find("cameras");
      if (cameras == part.end()) throw fail(at + ".cameras", "is missing");
      if (!cameras->is_array() || cameras->size() != 2 || !(*cameras)[0].is_number_integer() ||
          !(*cameras)[1].is_number_integer()) {
        throw fail(at + ".cameras", "must be [first, end], two integers");
      }
      const long long first = (*cameras)[0].get<long long>(), end = (*cameras)[1].get<long long>();
      if (first < 0 || end > (1 << 24) || first >= end) {
        throw fail(at + ".cameras", "[" + std::to_string(first) + ", " + std::to_string(end) +
                                        ") is not a range of cameras (0 <= first < end)");
      }
      if (first != next) {
        throw fail(
            at + ".cameras",
            "starts at camera " + std::to_string(first) +
                (i == 0 ? ", not 0" : ", but the part before it ends at " + std::to_string(next)) +
                " (the parts must cover the cameras in order, without gaps or overlaps)");
      }
      HolderRange range{{static_cast<int>(first), static_cast<int>(end)}, {}};
      const auto servers = part.find("servers");
      if (servers == part.end()) throw fail(at + ".servers", "is missing");
      if (!servers->is_array() || servers->empty())
        throw fail(at + ".servers", "must be a non-empty array of \"host:port\" strings");
      for (std::size_t s = 0; s < servers->size(); ++s) {
        const std::string where = at + ".servers[" + std::to_string(s) + "]";
        if (!(*servers)[s].is_string()) throw fail(where, "must be a \"host:port\" string");
        std::string server = (*servers)[s].get<std::string>();
        if (const std::string problem = server_problem(server); !problem.empty())
          throw fail(where, "\"" + server + "\" " + problem);
        range.servers.push_back(std::move(server));
      }
      next = range.cameras.end;
      ranges.push_back(std::move(range));
    }
  }
  return map;
}

void apply_partition_map(const PartitionMap& map, const fs::path& file, Catalog& catalog) {
  for (std::size_t i = 0; i < catalog.entries().size(); ++i) {
    const CatalogEntry& entry = catalog.entries()[i];
    const Dataset& d = *entry.dataset;
    const int cameras = d.geometry().camera_count();
    const auto found = map.find(entry.name);
    if (found == map.end()) {
      if (!d.is_part()) continue;
      throw Error("dataset " + entry.name + " is a part of a larger dataset (cameras " +
                  range_text(d.part()) + " of " + std::to_string(cameras) +
                  "): a partition map is needed to say which servers hold the others (" +
                  (file.empty() ? std::string("--partition-map FILE")
                                : file.string() + " has no entry \"" + entry.name + "\"") +
                  ")");
    }
    const std::vector<HolderRange>& ranges = found->second;
    if (ranges.back().cameras.end != cameras) {
      throw Error(file.string() + ": datasets." + entry.name + ": the parts end at camera " +
                  std::to_string(ranges.back().cameras.end) + ", the served dataset has " +
                  std::to_string(cameras) + " cameras (" + std::to_string(d.geometry().cameras_u) +
                  "x" + std::to_string(d.geometry().cameras_v) + ")");
    }
    if (d.is_part()) {
      const bool listed = std::any_of(ranges.begin(), ranges.end(),
                                      [&](const HolderRange& r) { return r.cameras == d.part(); });
      if (!listed) {
        throw Error(file.string() + ": datasets." + entry.name + ": no part is " +
                    range_text(d.part()) + ", the cameras " + d.path().string() + " holds");
      }
    }
    catalog.set_holders(static_cast<int>(i), ranges);
  }
}

std::string not_held_message(const CatalogEntry& entry, int camera) {
  const SlabGeometry& g = entry.dataset->geometry();
  std::string text = "dataset " + entry.name + ": camera (" + std::to_string(camera % g.cameras_u) +
                     ", " + std::to_string(camera / g.cameras_u) + ") is held by ";
  for (const HolderRange& r : entry.holders) {
    if (!r.cameras.contains(camera)) continue;
    for (std::size_t i = 0; i < r.servers.size(); ++i) text += (i ? ", " : "") + r.servers[i];
    return text;
  }
  return text + "no server in the partition map";
}

std::string render_not_held_message(const CatalogEntry& entry) {
  const CameraRange part = entry.dataset->part();
  return "renders need the whole dataset: this server holds cameras " + std::to_string(part.first) +
         ".." + std::to_string(part.end - 1) + " of " + entry.name;
}

}  // namespace lf::server
