// docs/protocol.md's hex examples are what the encoder writes: the test reads them out of the
// document and compares them byte for byte.
#include <map>

#include "protocol/messages.h"
#include "testing/testing.h"

namespace lf::protocol {
namespace {

std::map<std::string, std::vector<std::uint8_t>> documented_frames() {
  std::map<std::string, std::vector<std::uint8_t>> frames;
  for (const auto& [name, hex] : testing::documented_frames_hex()) {
    std::vector<std::uint8_t>& bytes = frames[name];
    for (std::size_t at = 0; at + 1 < hex.size(); at += 2) {
      bytes.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(at, 2), nullptr, 16)));
    }
  }
  return frames;
}

TEST_CASE("the protocol document's example frames are real") {
  const auto doc = documented_frames();
  static const std::uint8_t jpeg[] = {0xff, 0xd8, 0xff, 0xe0};
  Render render;
  render.dataset = "default";
  render.eye = {-0.649806, -0.375056, 16};
  render.look_at = {0, 0, -4};
  render.up = {0, 1, 0};
  render.fov_y_degrees = 5.72;
  render.width = render.height = 256;
  render.scheme = 1;
  render.encoding = ImageEncoding::kJpeg;
  render.jpeg_quality = 90;
  render.subsampling = Subsampling::k420;
  Render refocused = render;
  refocused.focal_disparity = 1.5;
  const RoomView first{.eye = render.eye,
                       .look_at = render.look_at,
                       .up = render.up,
                       .fov_y_degrees = render.fov_y_degrees,
                       .focal_disparity = 0};
  const RoomView moved{.eye = {0.5, 0.25, 16},
                       .look_at = {0, 0, -4},
                       .up = {0, 1, 0},
                       .fov_y_degrees = 5.72,
                       .focal_disparity = 1.5};
  const WantedFrame jpeg_frames{.width = 256,
                                .height = 256,
                                .scheme = 1,
                                .encoding = ImageEncoding::kJpeg,
                                .jpeg_quality = 90,
                                .subsampling = Subsampling::k420};
  const std::string room = "4f1c0b7e9a2d83c6e5b1f0a7d4c39e28";
  const std::map<std::string, std::vector<std::uint8_t>> expected = {
      {"HELLO", encode_frame(1, Hello{1, 1, 0, "lfloadgen", ""})},
      {"WELCOME", encode_frame(1, Welcome{1, 15, 65536, 64, "lfserver"})},
      {"GET_IMAGE",
       encode_frame(3, GetImage{"default", 7, 8, {64, 128, 64, 64}, WantedEncoding::kStored})},
      {"GET_IMAGE_DEPTH",
       encode_frame(
           3,
           GetImage{
               "default", 7, 8, {64, 128, 64, 64}, WantedEncoding::kStored, ImageLayer::kDepth})},
      {"IMAGE_PREFIX",
       encode_prefix(3,
                     ImageData{7, 8, {64, 128, 64, 64}, ImageEncoding::kJpeg, 0x1a2b3c4d, jpeg})},
      {"RENDER", encode_frame(4, render)},
      {"RENDER_REFOCUSED", encode_frame(4, refocused)},
      {"FRAME_PREFIX", encode_prefix(4, Frame{.width = 256,
                                              .height = 256,
                                              .encoding = ImageEncoding::kJpeg,
                                              .queued_us = 35,
                                              .cache_us = 1200,
                                              .render_us = 2400,
                                              .encode_us = 800,
                                              .crc32 = 0,
                                              .data = jpeg})},
      {"ERROR", encode_frame(5, ErrorReply{ErrorCode::kUnknownDataset, "no dataset named \"x\""})},
      {"ERROR_FORBIDDEN",
       encode_frame(2, ErrorReply{ErrorCode::kForbidden, "token for alice does not allow render"})},
      {"PING", encode_frame(6, Ping{42})},
      {"GET_DATASET", encode_frame(7, GetDataset{"default", WantedEncoding::kStored})},
      {"DATASET_END", encode_frame(7, DatasetEnd{256, 4096, 9298612})},
      {"GET_HOLDERS", encode_frame(8, GetHolders{"knights"})},
      {"HOLDERS", encode_frame(8, Holders{"knights",
                                          {{0, 145, 1, {"10.0.0.1:7700"}},
                                           {145, 289, 0, {"10.0.0.2:7700", "10.0.0.3:7700"}}}})},
      {"CREATE_ROOM", encode_frame(9, CreateRoom{.dataset = "default",
                                                 .policy = RoomPolicy::kSingleController,
                                                 .role = RoomRole::kController,
                                                 .wanted = jpeg_frames,
                                                 .view = first})},
      {"ROOM_JOINED", encode_frame(9, RoomJoined{.room = room,
                                                 .dataset = "default",
                                                 .policy = RoomPolicy::kSingleController,
                                                 .role = RoomRole::kController,
                                                 .member = 1,
                                                 .controller = 1,
                                                 .members = 1})},
      {"JOIN_ROOM",
       encode_frame(2, JoinRoom{.room = room, .role = RoomRole::kViewer, .wanted = WantedFrame{}})},
      {"MOVE_ROOM", encode_frame(10, MoveRoom{moved})},
      {"ROOM_VIEW", encode_frame(9, RoomViewUpdate{.sequence = 3,
                                                   .author = 1,
                                                   .controller = 1,
                                                   .members = 2,
                                                   .accepted_us = 81234567,
                                                   .view = moved})},
      {"LEAVE_ROOM", encode_frame(11, LeaveRoom{})},
      {"ROOM_LEFT", encode_frame(11, RoomLeft{42, 42, 3})},
  };
  CHECK(doc.size() == expected.size());
  for (const auto& [name, bytes] : expected) {
    CAPTURE(name);
    REQUIRE(doc.count(name) == 1);
    CHECK(doc.at(name) == bytes);
  }
}

}  // namespace
}  // namespace lf::protocol
