// SceneSpec as the JSON object datasets record in their provenance ("scene"), so a program can
// rebuild the scene a synthetic dataset was traced from.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>

#include "scene/scene.h"

namespace lf {

nlohmann::json to_json(const SceneSpec& spec);
// Throws lf::Error for a malformed object.
SceneSpec scene_spec_from_json(const nlohmann::json& object);

// The scene and supersampling of a synthetic dataset's provenance; empty for other datasets.
struct SyntheticSource {
  SceneSpec scene;
  int samples_per_axis = 1;
};
std::optional<SyntheticSource> synthetic_source(const nlohmann::json& provenance);

}  // namespace lf
