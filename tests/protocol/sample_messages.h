// One message of every type, with every field set: shared by the protocol tests and the tool
// that writes the fuzzing corpus.
#pragma once

#include <vector>

#include "protocol/messages.h"

namespace lf::protocol {

inline const std::uint8_t kData[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};

// One message of every type, with every field set to something other than its default.
inline std::vector<Message> every_message() {
  Metadata metadata;
  metadata.dataset = "default";
  metadata.cameras_u = 16;
  metadata.cameras_v = 15;
  metadata.camera_spacing_u = 0.125;
  metadata.camera_spacing_v = 0.25;
  metadata.focal_distance = 4;
  metadata.image_width = 256;
  metadata.image_height = 192;
  metadata.pixel_pitch_s = 1.0 / 128;
  metadata.pixel_pitch_t = 1.0 / 96;
  metadata.encoding = ImageEncoding::kJpeg;
  metadata.jpeg_quality = 90;
  metadata.subsampling = Subsampling::k444;
  metadata.tile_size = 64;
  metadata.background = {1, 2, 3};
  metadata.stored_bytes = 123456789012ull;
  metadata.recommended_focal_depth = 4.25;
  Render render;
  render.dataset = "default";
  render.eye = {-0.5, 0.25, 16};
  render.look_at = {0, 0, -4};
  render.up = {0, 1, 0};
  render.fov_y_degrees = 5.72;
  render.width = 640;
  render.height = 480;
  render.scheme = 3;
  render.encoding = ImageEncoding::kJpeg;
  render.jpeg_quality = 75;
  render.subsampling = Subsampling::k444;
  render.focal_disparity = -1.5;
  Stats stats;
  stats.uptime_ms = 1;
  stats.loops = 2;
  stats.connections_open = 3;
  stats.connections_total = 4;
  stats.requests = 5;
  stats.errors = 6;
  stats.renders = 7;
  stats.image_parts = 8;
  stats.bytes_in = 9;
  stats.bytes_out = 10;
  stats.cache_hits = 11;
  stats.cache_misses = 12;
  stats.queue_p50_us = 13;
  stats.queue_p99_us = 14;
  stats.render_p50_us = 15;
  stats.render_p99_us = 16;
  return {
      Hello{1, 1, 7, "lfloadgen", "secret"},
      Welcome{1, 15, 65536, 64, "lfserver"},
      ListDatasets{},
      DatasetList{{{"default", 16, 16, 256, 256, ImageEncoding::kJpeg, 64},
                   {"raw", 4, 3, 30, 20, ImageEncoding::kRaw, 0}}},
      GetMetadata{"default"},
      metadata,
      GetImage{"default", 3, 4, {64, 0, 64, 64}, WantedEncoding::kRaw},
      ImageData{3, 4, {64, 0, 64, 64}, ImageEncoding::kJpeg, 0xdeadbeef, kData},
      GetDataset{"default", WantedEncoding::kRaw},
      DatasetEnd{256, 4096, 9298612},
      render,
      Frame{.width = 640,
            .height = 480,
            .encoding = ImageEncoding::kRaw,
            .queued_us = 1,
            .cache_us = 2,
            .render_us = 3,
            .encode_us = 4,
            .crc32 = 0x12345678,
            .data = kData},
      Ping{42},
      Pong{42, 1000000},
      ErrorReply{ErrorCode::kInvalidViewpoint, "eye position is not finite"},
      ErrorReply{ErrorCode::kBusy, "alice may render 4 frames per second (burst 4): retry in 90 ms",
                 0.0875},
      Bye{},
      GetStats{},
      stats,
      GetHolders{"knights"},
      Holders{"knights", {{0, 145, 1, {}}, {145, 289, 0, {"10.0.0.2:7700", "10.0.0.3:7700"}}}},
      CreateRoom{.dataset = "default",
                 .policy = RoomPolicy::kMultipleControllers,
                 .role = RoomRole::kController,
                 .wanted = {.width = 320,
                            .height = 240,
                            .scheme = 3,
                            .encoding = ImageEncoding::kJpeg,
                            .jpeg_quality = 75,
                            .subsampling = Subsampling::k444},
                 .view = {.eye = {0.5, -0.25, 12},
                          .look_at = {0, 0, -4},
                          .up = {0, 1, 0},
                          .fov_y_degrees = 30,
                          .focal_disparity = -2.5}},
      JoinRoom{.room = "0123456789abcdef0123456789abcdef", .role = RoomRole::kViewer, .wanted = {}},
      RoomJoined{.room = "0123456789abcdef0123456789abcdef",
                 .dataset = "default",
                 .policy = RoomPolicy::kSingleController,
                 .role = RoomRole::kViewer,
                 .member = 7,
                 .controller = 1,
                 .members = 9},
      MoveRoom{{.eye = {1, 2, 3}, .look_at = {0, 0, -4}, .up = {0, 0, 1}, .fov_y_degrees = 45}},
      RoomViewUpdate{.sequence = 1234567890123,
                     .author = 3,
                     .controller = 0,
                     .members = 1000,
                     .accepted_us = 42,
                     .view = {.eye = {-1, 0, 9}, .look_at = {0, 0, 0}, .fov_y_degrees = 10}},
      LeaveRoom{},
      RoomLeft{1000, 998, 2},
  };
}

}  // namespace lf::protocol
