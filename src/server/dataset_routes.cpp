#include "server/dataset_routes.h"

#include <fmt/format.h>

#include <boost/beast/http/field.hpp>
#include <boost/beast/http/verb.hpp>
#include <charconv>
#include <optional>
#include <vector>

#include "server/partition_map.h"

namespace lf::server {

namespace http = boost::beast::http;

namespace {

std::string_view std_view(boost::beast::string_view v) {
  return {v.data(), v.size()};
}

// One year: the longest max-age caches are asked to honour (RFC 9111 advice).
constexpr const char* kImmutable = "public, max-age=31536000, immutable";

// The path's segments after "/datasets", percent-decoded; nullopt when an escape is malformed.
std::optional<std::vector<std::string>> segments_after_prefix(std::string_view path) {
  path.remove_prefix(kDatasetsPath.size());
  std::vector<std::string> out;
  while (!path.empty()) {
    if (path.front() != '/') return std::nullopt;
    path.remove_prefix(1);
    const std::size_t end = std::min(path.find('/'), path.size());
    std::string segment;
    for (std::size_t i = 0; i < end; ++i) {
      if (path[i] != '%') {
        segment += path[i];
        continue;
      }
      unsigned value = 0;
      if (i + 2 >= end) return std::nullopt;
      const auto [ptr, ec] = std::from_chars(path.data() + i + 1, path.data() + i + 3, value, 16);
      if (ec != std::errc() || ptr != path.data() + i + 3) return std::nullopt;
      segment += static_cast<char>(value);
      i += 2;
    }
    out.push_back(std::move(segment));
    path.remove_prefix(end);
  }
  return out;
}

// A decimal index in [0, limit), or -1.
int parse_index(const std::string& text, int limit) {
  int value = -1;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size() || value < 0 || value >= limit) {
    return -1;
  }
  return value;
}

// The value of `key` in the request target's query, or nullopt.
std::optional<std::string_view> query_value(std::string_view target, std::string_view key) {
  const std::size_t q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view query = target.substr(q + 1);
  while (!query.empty()) {
    const std::size_t amp = std::min(query.find('&'), query.size());
    const std::string_view pair = query.substr(0, amp);
    const std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) == key) {
      return eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1);
    }
    query.remove_prefix(std::min(amp + 1, query.size()));
  }
  return std::nullopt;
}

HttpResponse base(http::status status, const HttpRequest& request, const std::string& server_name) {
  HttpResponse r(status, request.version());
  r.set(http::field::server, server_name);
  r.keep_alive(request.keep_alive());
  return r;
}

std::string json_string(std::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      out += fmt::format("\\u{:04x}", u);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

HttpResponse list(const HttpRequest& request, const Catalog& catalog,
                  const std::string& server_name) {
  std::string body = "{\"datasets\": [";
  for (std::size_t i = 0; i < catalog.entries().size(); ++i) {
    const CatalogEntry& e = catalog.entries()[i];
    body += fmt::format("{}{{\"name\": {}, \"version\": \"{}\"}}", i == 0 ? "" : ", ",
                        json_string(e.name), e.dataset->version());
  }
  body += "]}\n";
  HttpResponse r = base(http::status::ok, request, server_name);
  r.set(http::field::cache_control, "no-cache");
  return with_body(std::move(r), request, std::move(body), "application/json");
}

HttpResponse manifest(const HttpRequest& request, const Dataset& dataset,
                      const std::string& server_name) {
  // Its own manifest's version: a part's manifest is not its whole's.
  const std::string etag = "\"" + dataset.manifest_version() + "\"";
  const bool unchanged = request[http::field::if_none_match] == etag;
  HttpResponse r =
      base(unchanged ? http::status::not_modified : http::status::ok, request, server_name);
  r.set(http::field::etag, etag);
  // The name may come to hold another dataset: revalidate each time (a 304 when unchanged).
  r.set(http::field::cache_control, "no-cache");
  if (unchanged) return r;
  return with_body(std::move(r), request, dataset.manifest_text(), "application/json");
}

// A single byte range "bytes=A-B", "bytes=A-" or "bytes=-N" of a body of `size` bytes, as
// [first, last]; nullopt for no range or several (served whole); {1, 0} when unsatisfiable.
struct ByteRange {
  std::uint64_t first = 0, last = 0;
  bool satisfiable() const { return first <= last; }
};
std::optional<ByteRange> byte_range(std::string_view header, std::uint64_t size) {
  constexpr std::string_view kUnit = "bytes=";
  if (header.substr(0, kUnit.size()) != kUnit) return std::nullopt;
  const std::string_view spec = header.substr(kUnit.size());
  if (spec.find(',') != std::string_view::npos) return std::nullopt;
  const std::size_t dash = spec.find('-');
  if (dash == std::string_view::npos) return std::nullopt;
  const auto number = [](std::string_view text) -> std::optional<std::uint64_t> {
    std::uint64_t v = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) return std::nullopt;
    return v;
  };
  const std::string_view a = spec.substr(0, dash), b = spec.substr(dash + 1);
  if (a.empty()) {  // the last N bytes
    const auto n = number(b);
    if (!n) return std::nullopt;
    if (*n == 0 || size == 0) return ByteRange{1, 0};
    return ByteRange{size - std::min(*n, size), size - 1};
  }
  const auto first = number(a);
  if (!first) return std::nullopt;
  std::uint64_t last = size == 0 ? 0 : size - 1;
  if (!b.empty()) {
    const auto l = number(b);
    if (!l || *l < *first) return std::nullopt;
    last = std::min(*l, last);
  }
  if (*first >= size) return ByteRange{1, 0};
  return ByteRange{*first, last};
}

HttpResponse tile(const HttpRequest& request, const CatalogEntry& entry,
                  const std::vector<std::string>& segments, const std::string& server_name) {
  const Dataset& dataset = *entry.dataset;
  const auto error = [&](http::status status, const std::string& text) {
    return error_response(status, text, request, server_name);
  };
  const SlabGeometry& g = dataset.geometry();
  const TileGrid& grid = dataset.tile_grid();
  const int j = parse_index(segments[2], g.cameras_u);
  const int k = parse_index(segments[3], g.cameras_v);
  if (j < 0 || k < 0) {
    return error(http::status::not_found,
                 fmt::format("no camera ({},{}) in the {}x{} grid", segments[2], segments[3],
                             g.cameras_u, g.cameras_v));
  }
  const int row = parse_index(segments[5], grid.tiles_y());
  const int column = parse_index(segments[6], grid.tiles_x());
  if (row < 0 || column < 0) {
    return error(http::status::not_found,
                 fmt::format("no tile ({},{}): images have {} rows of {} tiles", segments[5],
                             segments[6], grid.tiles_y(), grid.tiles_x()));
  }
  const std::string version = dataset.version();
  if (const auto wanted = query_value(std_view(request.target()), "v");
      wanted && *wanted != version) {
    return error(http::status::not_found,
                 fmt::format("dataset version {} is not served here (this one is {})",
                             std::string(*wanted), version));
  }
  const int camera = g.camera_index(j, k);
  if (!dataset.holds(camera))
    return error(http::status::not_found, not_held_message(entry, camera));
  const int index = row * grid.tiles_x() + column;
  const std::span<const std::uint8_t> bytes = dataset.tile_bytes(camera, index);
  const std::uint32_t crc = dataset.tile_crc(camera, index);
  const std::string etag = fmt::format("\"{:08x}-{}\"", crc, version);
  const bool unchanged = request[http::field::if_none_match] == etag;
  HttpResponse r =
      base(unchanged ? http::status::not_modified : http::status::ok, request, server_name);
  r.set(http::field::etag, etag);
  r.set(http::field::cache_control, kImmutable);
  r.set(http::field::accept_ranges, "bytes");
  if (unchanged) return r;
  // What a raw tile's bytes need to be read, and what lets a client check them.
  const TileRect rect = grid.rect(index);
  r.set("X-Lightfield-Rect", fmt::format("{},{},{},{}", rect.x, rect.y, rect.width, rect.height));
  r.set("X-Lightfield-CRC32", fmt::format("{:08x}", crc));
  const char* type =
      dataset.spec().encoding == Encoding::kJpeg ? "image/jpeg" : "application/octet-stream";
  std::optional<ByteRange> range;
  if (const auto header = request.find(http::field::range); header != request.end()) {
    // A range applies only to the version the client has (If-Range), or unconditionally.
    const auto if_range = request.find(http::field::if_range);
    if (if_range == request.end() || if_range->value() == etag) {
      range = byte_range(std_view(header->value()), bytes.size());
    }
  }
  if (range && !range->satisfiable()) {
    HttpResponse refused = error(http::status::range_not_satisfiable,
                                 fmt::format("the tile has {} bytes", bytes.size()));
    refused.set(http::field::content_range, fmt::format("bytes */{}", bytes.size()));
    return refused;
  }
  std::string body;
  if (range) {
    r.result(http::status::partial_content);
    r.set(http::field::content_range,
          fmt::format("bytes {}-{}/{}", range->first, range->last, bytes.size()));
    body.assign(reinterpret_cast<const char*>(bytes.data()) + range->first,
                range->last - range->first + 1);
  } else {
    body.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }
  return with_body(std::move(r), request, std::move(body), type);
}

}  // namespace

std::string dataset_of_path(std::string_view path) {
  const auto segments = segments_after_prefix(path);
  return segments && !segments->empty() ? segments->front() : std::string();
}

HttpResponse answer_dataset(const HttpRequest& request, const Catalog& catalog,
                            const std::string& server_name) {
  if (auto refused = method_refusal(request, server_name)) return std::move(*refused);
  const std::string_view target = std_view(request.target());
  const std::string_view path = target.substr(0, target.find('?'));
  auto segments = segments_after_prefix(path);
  if (!segments) {
    return error_response(http::status::bad_request, "malformed path: " + std::string(path),
                          request, server_name);
  }
  if (!segments->empty() && segments->back().empty()) segments->pop_back();  // a trailing '/'
  if (segments->empty()) return list(request, catalog, server_name);
  const int index = catalog.find((*segments)[0]);
  if (index < 0) {
    return error_response(http::status::not_found, "no dataset named " + (*segments)[0], request,
                          server_name);
  }
  const Dataset& dataset = *catalog.at(index).dataset;
  if (segments->size() == 2 && (*segments)[1] == "manifest.json") {
    return manifest(request, dataset, server_name);
  }
  if (segments->size() == 7 && (*segments)[1] == "cameras" && (*segments)[4] == "tiles") {
    return tile(request, catalog.at(index), *segments, server_name);
  }
  return error_response(http::status::not_found,
                        "no such resource: " + std::string(path) +
                            " (datasets have manifest.json and cameras/J/K/tiles/R/C)",
                        request, server_name);
}

}  // namespace lf::server
