lf_add_library(scene
  SOURCES acquire.cpp scene.cpp scene_json.cpp
  DEPS lf::render lf::common nlohmann_json::nlohmann_json)
