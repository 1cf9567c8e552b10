#include "scene/scene_json.h"

#include "common/error.h"

namespace lf {

nlohmann::json to_json(const SceneSpec& s) {
  return {{"seed", s.seed},
          {"primitives", s.primitives},
          {"focal_distance", s.focal_distance},
          {"extent", s.extent},
          {"depth", s.depth}};
}

SceneSpec scene_spec_from_json(const nlohmann::json& o) {
  try {
    SceneSpec s;
    s.seed = o.at("seed").get<std::uint64_t>();
    s.primitives = o.at("primitives").get<int>();
    s.focal_distance = o.at("focal_distance").get<double>();
    s.extent = o.at("extent").get<double>();
    s.depth = o.at("depth").get<double>();
    validate(s);
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("scene description is malformed: ") + e.what());
  }
}

std::optional<SyntheticSource> synthetic_source(const nlohmann::json& provenance) {
  if (!provenance.is_object() || !provenance.contains("scene")) return std::nullopt;
  SyntheticSource source;
  source.scene = scene_spec_from_json(provenance.at("scene"));
  if (provenance.contains("samples_per_axis") &&
      provenance.at("samples_per_axis").is_number_integer()) {
    source.samples_per_axis = provenance.at("samples_per_axis").get<int>();
  }
  return source;
}

}  // namespace lf
