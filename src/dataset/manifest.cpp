#include "dataset/manifest.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "codec/depth_tile.h"

namespace lf::detail {
namespace {

using nlohmann::json;

std::string hex32(std::uint32_t v) {
  char text[9];
  std::snprintf(text, sizeof text, "%08x", v);
  return text;
}

[[noreturn]] void fail(const std::string& field, const std::string& what) {
  throw Error(field + ": " + what);
}

const json& member(const json& object, const std::string& parent, const char* key) {
  const std::string field = parent.empty() ? key : parent + "." + key;
  if (!object.is_object()) fail(parent.empty() ? "manifest" : parent, "must be an object");
  const auto it = object.find(key);
  if (it == object.end()) fail(field, "is missing");
  return *it;
}

void only_keys(const json& object, const std::string& parent, std::set<std::string> allowed) {
  for (const auto& [key, value] : object.items()) {
    if (!allowed.contains(key))
      fail(parent.empty() ? key : parent + "." + key, "is not a known field");
  }
}

long long integer(const json& v, const std::string& field, long long lo, long long hi) {
  if (!v.is_number_integer()) fail(field, "must be an integer");
  const long long n = v.get<long long>();
  if (n < lo || n > hi)
    fail(field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return n;
}

double number(const json& v, const std::string& field) {
  if (!v.is_number()) fail(field, "must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(field, "must be finite");
  return d;
}

std::string text(const json& v, const std::string& field) {
  if (!v.is_string()) fail(field, "must be a string");
  return v.get<std::string>();
}

const json& pair(const json& v, const std::string& field) {
  if (!v.is_array() || v.size() != 2) fail(field, "must be an array of 2 values");
  return v;
}

std::uint32_t crc_from_hex(const json& v, const std::string& field) {
  const std::string s = text(v, field);
  if (s.size() != 8 || s.find_first_not_of("0123456789abcdef") != std::string::npos) {
    fail(field, "must be 8 lowercase hex digits");
  }
  return static_cast<std::uint32_t>(std::stoul(s, nullptr, 16));
}

// One entry per camera, {"camera": [j, k], "bytes": B, "crc32": "8 hex"}, in camera order.
json image_list(const SlabGeometry& g, const std::vector<std::uint64_t>& bytes,
                const std::vector<std::uint32_t>& crcs) {
  json images = json::array();
  for (int k = 0; k < g.cameras_v; ++k) {
    for (int j = 0; j < g.cameras_u; ++j) {
      const auto i = static_cast<std::size_t>(g.camera_index(j, k));
      images.push_back({{"camera", {j, k}}, {"bytes", bytes[i]}, {"crc32", hex32(crcs[i])}});
    }
  }
  return images;
}

// The inverse: every camera listed exactly once, in any order.
void parse_image_list(const json& images, const std::string& field, const SlabGeometry& g,
                      std::vector<std::uint64_t>& bytes, std::vector<std::uint32_t>& crcs) {
  if (!images.is_array()) fail(field, "must be an array");
  const auto count = static_cast<std::size_t>(g.camera_count());
  if (images.size() != count) {
    fail(field, "has " + std::to_string(images.size()) + " entries, the " +
                    std::to_string(g.cameras_u) + "x" + std::to_string(g.cameras_v) +
                    " grid needs " + std::to_string(count));
  }
  crcs.assign(count, 0);
  bytes.assign(count, 0);
  std::vector<bool> seen(count, false);
  for (std::size_t i = 0; i < images.size(); ++i) {
    const std::string entry = field + "[" + std::to_string(i) + "]";
    const json& image = images[i];
    only_keys(image, entry, {"camera", "bytes", "crc32"});
    const json& cam = pair(member(image, entry, "camera"), entry + ".camera");
    const int j = static_cast<int>(integer(cam[0], entry + ".camera[0]", 0, g.cameras_u - 1));
    const int k = static_cast<int>(integer(cam[1], entry + ".camera[1]", 0, g.cameras_v - 1));
    const auto index = static_cast<std::size_t>(g.camera_index(j, k));
    if (seen[index])
      fail(entry + ".camera",
           "camera (" + std::to_string(j) + "," + std::to_string(k) + ") is listed twice");
    seen[index] = true;
    bytes[index] = static_cast<std::uint64_t>(
        integer(member(image, entry, "bytes"), entry + ".bytes", 1, 1ll << 40));
    crcs[index] = crc_from_hex(member(image, entry, "crc32"), entry + ".crc32");
  }
}

}  // namespace

json to_json(const Manifest& m) {
  const DatasetSpec& s = m.spec;
  const SlabGeometry& g = s.geometry;
  json encoding = {{"type", to_string(s.encoding)}};
  if (s.encoding == Encoding::kJpeg) {
    encoding["quality"] = s.jpeg_quality;
    encoding["subsampling"] = to_string(s.subsampling);
  }
  json out = {
      {"format", kManifestFormat},
      {"version", kManifestVersion},
      {"geometry",
       {{"cameras", {g.cameras_u, g.cameras_v}},
        {"camera_spacing", {g.camera_spacing_u, g.camera_spacing_v}},
        {"focal_distance", g.focal_distance},
        {"image_size", {g.image_width, g.image_height}},
        {"pixel_pitch", {g.pixel_pitch_s, g.pixel_pitch_t}}}},
      {"channels", 3},
      {"encoding", encoding},
      {"tile_size", s.tile_size},
      {"background", {s.background.r, s.background.g, s.background.b}},
      {"pack", {{"file", kPackFile}, {"bytes", m.pack_bytes}}},
      {"images", image_list(g, m.image_bytes, m.image_crcs)},
      {"provenance", s.provenance},
  };
  if (s.focus) {
    out["focus"] = {{"recommended_depth", s.focus->recommended_depth},
                    {"depth_range", {s.focus->nearest, s.focus->farthest}}};
  }
  if (s.depth) {
    out["depth"] = {{"file", kDepthPackFile},
                    {"bytes", m.depth_pack_bytes},
                    {"encoding", kDepthEncoding},
                    {"images", image_list(g, m.depth_bytes, m.depth_crcs)},
                    {"disparity_range", {m.depth_disparities.low, m.depth_disparities.high}}};
  }
  if (m.is_part) {
    out["part"] = {{"cameras", {m.part_cameras.first, m.part_cameras.end}},
                   {"whole_version", m.whole_version}};
  }
  return out;
}

Manifest parse_manifest(const std::string& manifest_text) {
  json root;
  try {
    root = json::parse(manifest_text);
  } catch (const json::parse_error& e) {
    fail("manifest", std::string("is not valid JSON (") + e.what() + ")");
  }
  if (!root.is_object()) fail("manifest", "must be a JSON object");
  only_keys(root, "",
            {"format", "version", "geometry", "channels", "encoding", "tile_size", "background",
             "pack", "images", "provenance", "part", "focus", "depth"});
  if (text(member(root, "", "format"), "format") != kManifestFormat) {
    fail("format", std::string("must be \"") + kManifestFormat + "\"");
  }
  const long long version = integer(member(root, "", "version"), "version", 0, 1 << 30);
  if (version != kManifestVersion) {
    fail("version", std::to_string(version) + " is not supported (this build reads version " +
                        std::to_string(kManifestVersion) + ")");
  }

  Manifest m;
  DatasetSpec& s = m.spec;
  SlabGeometry& g = s.geometry;
  const json& geo = member(root, "", "geometry");
  only_keys(geo, "geometry",
            {"cameras", "camera_spacing", "focal_distance", "image_size", "pixel_pitch"});
  const json& cameras = pair(member(geo, "geometry", "cameras"), "geometry.cameras");
  g.cameras_u = static_cast<int>(integer(cameras[0], "geometry.cameras[0]", 2, 4096));
  g.cameras_v = static_cast<int>(integer(cameras[1], "geometry.cameras[1]", 2, 4096));
  const json& spacing = pair(member(geo, "geometry", "camera_spacing"), "geometry.camera_spacing");
  g.camera_spacing_u = number(spacing[0], "geometry.camera_spacing[0]");
  g.camera_spacing_v = number(spacing[1], "geometry.camera_spacing[1]");
  g.focal_distance = number(member(geo, "geometry", "focal_distance"), "geometry.focal_distance");
  const json& size = pair(member(geo, "geometry", "image_size"), "geometry.image_size");
  g.image_width = static_cast<int>(integer(size[0], "geometry.image_size[0]", 2, 16384));
  g.image_height = static_cast<int>(integer(size[1], "geometry.image_size[1]", 2, 16384));
  const json& pitch = pair(member(geo, "geometry", "pixel_pitch"), "geometry.pixel_pitch");
  g.pixel_pitch_s = number(pitch[0], "geometry.pixel_pitch[0]");
  g.pixel_pitch_t = number(pitch[1], "geometry.pixel_pitch[1]");
  try {
    validate(g);
  } catch (const Error& e) {
    fail("geometry", e.what());
  }

  if (integer(member(root, "", "channels"), "channels", 0, 64) != 3)
    fail("channels", "must be 3 (RGB)");

  const json& enc = member(root, "", "encoding");
  s.encoding = [&] {
    try {
      return parse_encoding(text(member(enc, "encoding", "type"), "encoding.type"));
    } catch (const Error& e) {
      fail("encoding.type", e.what());
    }
  }();
  if (s.encoding == Encoding::kJpeg) {
    only_keys(enc, "encoding", {"type", "quality", "subsampling"});
    s.jpeg_quality =
        static_cast<int>(integer(member(enc, "encoding", "quality"), "encoding.quality", 1, 100));
    try {
      s.subsampling = parse_chroma_subsampling(
          text(member(enc, "encoding", "subsampling"), "encoding.subsampling"));
    } catch (const Error& e) {
      fail("encoding.subsampling", e.what());
    }
  } else {
    only_keys(enc, "encoding", {"type"});
  }
  s.tile_size = static_cast<int>(integer(member(root, "", "tile_size"), "tile_size", 0, 16384));

  const json& bg = member(root, "", "background");
  if (!bg.is_array() || bg.size() != 3) fail("background", "must be an array of 3 integers");
  s.background = {static_cast<std::uint8_t>(integer(bg[0], "background[0]", 0, 255)),
                  static_cast<std::uint8_t>(integer(bg[1], "background[1]", 0, 255)),
                  static_cast<std::uint8_t>(integer(bg[2], "background[2]", 0, 255))};

  const json& pack = member(root, "", "pack");
  only_keys(pack, "pack", {"file", "bytes"});
  if (text(member(pack, "pack", "file"), "pack.file") != kPackFile) {
    fail("pack.file", std::string("must be \"") + kPackFile + "\"");
  }
  m.pack_bytes = static_cast<std::uint64_t>(
      integer(member(pack, "pack", "bytes"), "pack.bytes", 0, 1ll << 50));

  parse_image_list(member(root, "", "images"), "images", g, m.image_bytes, m.image_crcs);

  if (const auto depth = root.find("depth"); depth != root.end()) {
    if (!depth->is_object()) fail("depth", "must be an object");
    only_keys(*depth, "depth", {"file", "bytes", "encoding", "images", "disparity_range"});
    if (text(member(*depth, "depth", "file"), "depth.file") != kDepthPackFile)
      fail("depth.file", std::string("must be \"") + kDepthPackFile + "\"");
    m.depth_pack_bytes = static_cast<std::uint64_t>(
        integer(member(*depth, "depth", "bytes"), "depth.bytes", 0, 1ll << 50));
    const std::string encoding = text(member(*depth, "depth", "encoding"), "depth.encoding");
    if (encoding != kDepthEncoding) {
      fail("depth.encoding", "\"" + encoding + "\" is not a depth encoding (this build reads \"" +
                                 kDepthEncoding + "\")");
    }
    parse_image_list(member(*depth, "depth", "images"), "depth.images", g, m.depth_bytes,
                     m.depth_crcs);
    const json& range = member(*depth, "depth", "disparity_range");
    if (!range.is_array() || range.size() != 2)
      fail("depth.disparity_range", "must be [low, high]");
    m.depth_disparities = {number(range[0], "depth.disparity_range[0]"),
                           number(range[1], "depth.disparity_range[1]")};
    if (!(m.depth_disparities.low <= m.depth_disparities.high))
      fail("depth.disparity_range", "low is above high");
    s.depth = true;
  }

  if (const auto part = root.find("part"); part != root.end()) {
    only_keys(*part, "part", {"cameras", "whole_version"});
    const json& range = pair(member(*part, "part", "cameras"), "part.cameras");
    const long long cameras_total = g.camera_count();
    m.is_part = true;
    m.part_cameras.first =
        static_cast<int>(integer(range[0], "part.cameras[0]", 0, cameras_total - 1));
    m.part_cameras.end = static_cast<int>(integer(range[1], "part.cameras[1]", 1, cameras_total));
    if (m.part_cameras.first >= m.part_cameras.end) {
      fail("part.cameras", "first " + std::to_string(m.part_cameras.first) + " is not before end " +
                               std::to_string(m.part_cameras.end));
    }
    if (m.part_cameras.first == 0 && m.part_cameras.end == cameras_total) {
      fail("part.cameras", "[0, " + std::to_string(cameras_total) +
                               ") is every camera: a whole dataset has no part field");
    }
    crc_from_hex(member(*part, "part", "whole_version"), "part.whole_version");
    m.whole_version = member(*part, "part", "whole_version").get<std::string>();
  } else {
    m.part_cameras = {0, g.camera_count()};
  }

  const json& provenance = member(root, "", "provenance");
  if (!provenance.is_object()) fail("provenance", "must be an object");
  s.provenance = provenance;
  if (const auto focus = root.find("focus"); focus != root.end()) {
    if (!focus->is_object()) fail("focus", "must be an object");
    only_keys(*focus, "focus", {"recommended_depth", "depth_range"});
    const json& range = member(*focus, "focus", "depth_range");
    if (!range.is_array() || range.size() != 2)
      fail("focus.depth_range", "must be [nearest, farthest]");
    s.focus = SceneFocus{
        number(member(*focus, "focus", "recommended_depth"), "focus.recommended_depth"),
        number(range[0], "focus.depth_range[0]"), number(range[1], "focus.depth_range[1]")};
  }
  try {
    validate(s);
  } catch (const Error& e) {
    fail("manifest", e.what());
  }
  return m;
}

}  // namespace lf::detail
