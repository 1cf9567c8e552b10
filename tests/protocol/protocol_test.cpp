#include "protocol/messages.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "protocol/wire.h"
#include "sample_messages.h"
#include "testing/testing.h"

namespace lf::protocol {
namespace {

Decoded decode_frame(std::span<const std::uint8_t> frame) {
  FrameHeader header;
  REQUIRE(parse_header(frame, header) == HeaderStatus::kOk);
  REQUIRE(header.payload_length == frame.size() - kHeaderBytes);
  return decode_payload(header, frame.subspan(kHeaderBytes));
}

TEST_CASE("every message survives a round trip") {
  std::uint32_t id = 100;
  for (const Message& m : every_message()) {
    CAPTURE(name_of(type_of(m)));
    const auto frame = encode_frame(id, m);
    FrameHeader header;
    REQUIRE(parse_header(frame, header) == HeaderStatus::kOk);
    CHECK(header.request_id == id);
    CHECK(header.type == type_of(m));
    const Decoded d = decode_payload(header, std::span(frame).subspan(kHeaderBytes));
    REQUIRE_MESSAGE(d.ok, d.what);
    CHECK(d.message == m);
    ++id;
  }
}

TEST_CASE("a prefix followed by its data is the whole frame") {
  const ImageData image{1, 2, {0, 0, 5, 2}, ImageEncoding::kRaw, 99, kData};
  auto joined = encode_prefix(7, image);
  joined.insert(joined.end(), std::begin(kData), std::end(kData));
  CHECK(joined == encode_frame(7, image));
  const Frame frame{.width = 2,
                    .height = 2,
                    .encoding = ImageEncoding::kJpeg,
                    .queued_us = 5,
                    .cache_us = 6,
                    .render_us = 7,
                    .encode_us = 8,
                    .data = kData};
  joined = encode_prefix(8, frame);
  joined.insert(joined.end(), std::begin(kData), std::end(kData));
  CHECK(joined == encode_frame(8, frame));
}

TEST_CASE("the header layout is as documented") {
  const auto frame = encode_frame(0x01020304, Ping{0x1122334455667788ull});
  const std::vector<std::uint8_t> expected = {'L',  'F',  'S',  'V',  1,    13,   0,    0,
                                              0x04, 0x03, 0x02, 0x01, 8,    0,    0,    0,
                                              0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11};
  CHECK(frame == expected);
}

TEST_CASE("headers: bad magic, bad version, too large, incomplete") {
  auto frame = encode_frame(1, Ping{1});
  FrameHeader h;
  CHECK(parse_header(std::span(frame).first(3), h) == HeaderStatus::kNeedMore);
  CHECK(parse_header(std::span(frame).first(15), h) == HeaderStatus::kNeedMore);
  auto bad = frame;
  bad[0] = 'G';
  CHECK(parse_header(bad, h) == HeaderStatus::kBadMagic);
  CHECK(parse_header(std::span(bad).first(1), h) ==
        HeaderStatus::kBadMagic);  // known from the first byte
  bad = frame;
  bad[4] = 2;
  CHECK(parse_header(bad, h) == HeaderStatus::kBadVersion);
  std::vector<std::uint8_t> big;
  append_header(big, Render::kType, 1, 70000);
  CHECK(parse_header(big, h, 65536) == HeaderStatus::kTooLarge);
  CHECK(parse_header(big, h, 80000) == HeaderStatus::kOk);
  big.clear();
  append_header(big, Render::kType, 1, kMaxPayloadBytes + 1);
  CHECK(parse_header(big, h, std::numeric_limits<std::uint32_t>::max()) == HeaderStatus::kTooLarge);
}

TEST_CASE("every truncation of every message is malformed, and so are trailing bytes") {
  for (const Message& m : every_message()) {
    CAPTURE(name_of(type_of(m)));
    const auto frame = encode_frame(1, m);
    FrameHeader header;
    REQUIRE(parse_header(frame, header) == HeaderStatus::kOk);
    const auto payload = std::span(frame).subspan(kHeaderBytes);
    // A message whose last field is optional (RENDER, METADATA) also decodes without it, as the
    // same message with that field zero.
    Message without_tail = m;
    std::visit(
        [](auto& message) {
          if constexpr (requires { message.focal_disparity; }) message.focal_disparity = 0;
          if constexpr (requires { message.recommended_focal_depth; })
            message.recommended_focal_depth = 0;
          if constexpr (requires { message.retry_after_s; }) message.retry_after_s = 0;
        },
        without_tail);
    const bool optional_tail = !(without_tail == m);
    for (std::size_t n = 0; n < payload.size(); ++n) {
      const Decoded d = decode_payload(header, payload.first(n));
      if (optional_tail && n == payload.size() - 8) {
        REQUIRE_MESSAGE(d.ok, d.what);
        CHECK(d.message == without_tail);
        continue;
      }
      CHECK_FALSE(d.ok);
      CHECK(d.error == ErrorCode::kMalformed);
    }
    CHECK(optional_tail ==
          (std::holds_alternative<Render>(m) || std::holds_alternative<Metadata>(m) ||
           (std::holds_alternative<ErrorReply>(m) && std::get<ErrorReply>(m).retry_after_s != 0)));
    if (optional_tail) {
      // The field present but 0 (or -0) is not the message without it: one encoding each.
      for (const double zero : {0.0, -0.0}) {
        std::vector<std::uint8_t> explicit_zero(payload.begin(), payload.end() - 8);
        std::uint64_t bits = 0;
        std::memcpy(&bits, &zero, sizeof bits);
        for (int b = 0; b < 8; ++b)
          explicit_zero.push_back(static_cast<std::uint8_t>(bits >> (8 * b)));
        const Decoded d = decode_payload(header, explicit_zero);
        CHECK_FALSE(d.ok);
        CHECK(d.error == ErrorCode::kMalformed);
        CHECK(d.what.find("last optional field is present but 0") != std::string::npos);
      }
    }
    std::vector<std::uint8_t> longer(payload.begin(), payload.end());
    longer.push_back(0);
    const Decoded d = decode_payload(header, longer);
    CHECK_FALSE(d.ok);
    CHECK(d.error == ErrorCode::kMalformed);
    // Where a one-byte optional field may follow (GET_IMAGE's layer, METADATA's depth flag), the
    // byte is that field, present but 0.
    CHECK((d.what.find("trailing bytes") != std::string::npos ||
           d.what.find("last optional field is present but 0") != std::string::npos));
  }
}

TEST_CASE("several optional last fields: written up to the last that is not zero, read in order") {
  Metadata m;
  m.dataset = "d";
  const auto payload_of = [](const Message& message) {
    const auto frame = encode_frame(1, message);
    return std::vector<std::uint8_t>(frame.begin() + kHeaderBytes, frame.end());
  };
  const auto decode = [](MessageType type, const std::vector<std::uint8_t>& payload) {
    FrameHeader h;
    h.type = type;
    return decode_payload(h, payload);
  };
  const std::size_t bare = payload_of(m).size();
  // A dataset with depth maps and no recommended depth: the recommended depth is sent as 0, and
  // a disparity range of zero width at 0 is the flag alone.
  m.depth_maps = 1;
  CHECK(payload_of(m).size() == bare + 9);
  m.depth_disparity_high = 2.5;
  auto payload = payload_of(m);
  REQUIRE(payload.size() == bare + 25);
  Decoded d = decode(Metadata::kType, payload);
  REQUIRE_MESSAGE(d.ok, d.what);
  CHECK(std::get<Metadata>(d.message) == m);
  // Every shorter tail that ends in a whole field decodes as the message with the rest 0, but for
  // one ending in a field that is 0 (recommended, low): it has another encoding, shorter.
  Metadata prefix = m;
  prefix.depth_disparity_high = 0;
  d = decode(Metadata::kType, {payload.begin(), payload.end() - 8});
  CHECK_FALSE(d.ok);  // ends in low = 0
  CHECK(d.what.find("last optional field is present but 0") != std::string::npos);
  d = decode(Metadata::kType, {payload.begin(), payload.end() - 16});
  REQUIRE_MESSAGE(d.ok, d.what);
  CHECK(std::get<Metadata>(d.message) == prefix);
  d = decode(Metadata::kType, {payload.begin(), payload.end() - 17});
  CHECK_FALSE(d.ok);  // ends in recommended = 0
  for (const std::size_t cut : {1, 2, 7, 10, 18, 24}) {
    CAPTURE(cut);
    d = decode(Metadata::kType, {payload.begin(), payload.end() - static_cast<long>(cut)});
    CHECK_FALSE(d.ok);
    CHECK(d.error == ErrorCode::kMalformed);
  }
  // The range must be a range, and only with depth maps.
  m.depth_disparity_low = 3;
  d = decode(Metadata::kType, payload_of(m));
  CHECK(d.error == ErrorCode::kOutOfRange);
  CHECK(d.what.find("low is above its high") != std::string::npos);
  m.depth_disparity_low = -1;
  m.depth_maps = 0;
  d = decode(Metadata::kType, payload_of(m));
  CHECK(d.error == ErrorCode::kOutOfRange);
  m.depth_maps = 2;
  CHECK(decode(Metadata::kType, payload_of(m)).error == ErrorCode::kOutOfRange);

  // GET_IMAGE's layer: absent for images, one byte for depth, as stored only.
  GetImage g{"d", 1, 2, {0, 0, 16, 16}, WantedEncoding::kStored};
  const std::size_t image_bytes = payload_of(g).size();
  g.layer = ImageLayer::kDepth;
  payload = payload_of(g);
  REQUIRE(payload.size() == image_bytes + 1);
  d = decode(GetImage::kType, payload);
  REQUIRE_MESSAGE(d.ok, d.what);
  CHECK(std::get<GetImage>(d.message) == g);
  payload.back() = 0;
  CHECK(decode(GetImage::kType, payload).error == ErrorCode::kMalformed);
  payload.back() = 2;
  CHECK(decode(GetImage::kType, payload).what.find("layer 2") != std::string::npos);
  g.encoding = WantedEncoding::kRaw;
  d = decode(GetImage::kType, payload_of(g));
  CHECK(d.error == ErrorCode::kOutOfRange);
  CHECK(d.what.find("depth tiles are sent as stored only") != std::string::npos);
}

TEST_CASE("fields out of range are refused with what is wrong") {
  const auto check = [](const Message& m, std::size_t offset, std::uint8_t value,
                        const char* text) {
    auto frame = encode_frame(1, m);
    frame[kHeaderBytes + offset] = value;
    const Decoded d = decode_frame(frame);
    CHECK_FALSE(d.ok);
    CHECK(d.error == ErrorCode::kOutOfRange);
    CHECK(d.what.find(text) != std::string::npos);
  };
  Render r;
  r.dataset = "d";
  r.width = r.height = 8;
  // Render payload: string (2+1), 10 doubles (80), width, height (4), scheme, encoding, quality,
  // subsampling.
  check(r, 87, 5, "scheme 5");
  check(r, 88, 2, "encoding 2");
  check(r, 90, 2, "subsampling 2");
  check(r, 83, 0, "frame size");  // width low byte 0: width 0
  r.encoding = ImageEncoding::kJpeg;
  check(r, 89, 0, "JPEG quality 0");
  check(GetImage{"d", 0, 0, {}, WantedEncoding::kStored}, 15, 3, "wanted encoding 3");
  check(GetDataset{"d", WantedEncoding::kStored}, 3, 2, "wanted encoding 2");
  // Holders payload: string (2+1), part count (2), then first (4), end (4), here.
  const Holders holders{"d", {{0, 4, 1, {"a:1"}}, {4, 12, 0, {}}}};
  check(holders, 5, 1, "part [1, 4) does not follow camera 0");
  check(holders, 13, 2, "here 2 is not 0 or 1");
  check(holders, 9, 0, "part [0, 0) does not follow camera 0");
  auto frame = encode_frame(1, GetImage{"d", 0, 0, {0, 0, 0, 0}, WantedEncoding::kStored});
  frame[kHeaderBytes + 11] = 5;  // width 5, height 0
  CHECK(decode_frame(frame).error == ErrorCode::kOutOfRange);
}

TEST_CASE("unknown types and over-long strings") {
  std::vector<std::uint8_t> frame;
  append_header(frame, static_cast<MessageType>(99), 1, 0);
  FrameHeader h;
  REQUIRE(parse_header(frame, h) == HeaderStatus::kOk);
  const Decoded d = decode_payload(h, {});
  CHECK(d.error == ErrorCode::kUnknownType);
  CHECK(d.what == "message type 99 is unknown");
  // A dataset name claiming 300 bytes (the limit is 255).
  std::vector<std::uint8_t> payload = {0x2C, 0x01};
  payload.resize(2 + 300, 'a');
  h.type = GetMetadata::kType;
  CHECK(decode_payload(h, payload).error == ErrorCode::kMalformed);
}

TEST_CASE("the fuzzing corpus holds valid frames of every type") {
  namespace fs = std::filesystem;
  std::set<MessageType> valid_types;  // of the files holding exactly one valid frame
  for (const auto& entry : fs::directory_iterator(LF_FUZZ_CORPUS)) {
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    FrameHeader h;
    if (parse_header(bytes, h) == HeaderStatus::kOk &&
        bytes.size() == kHeaderBytes + h.payload_length &&
        decode_payload(h, std::span(bytes).subspan(kHeaderBytes)).ok) {
      valid_types.insert(h.type);
    }
  }
  for (const Message& m : every_message()) {
    CAPTURE(name_of(type_of(m)));
    CHECK(valid_types.count(type_of(m)) == 1);
  }
}

}  // namespace
}  // namespace lf::protocol

namespace lf {
namespace {

TEST_CASE(
    "valid_utf8 replaces each byte of an ill-formed sequence with U+FFFD and cuts on a "
    "character boundary") {
  using protocol::valid_utf8;
  const std::string fffd = "\xef\xbf\xbd";
  CHECK(valid_utf8("plain ASCII", 100) == "plain ASCII");
  CHECK(valid_utf8("\xc3\xa9\xe2\x82\xac\xf0\x9f\x99\x82", 100) ==
        "\xc3\xa9\xe2\x82\xac\xf0\x9f\x99\x82");  // 2, 3 and 4 bytes
  CHECK(valid_utf8("a\xff"
                   "b",
                   100) == "a" + fffd + "b");                               // never a lead byte
  CHECK(valid_utf8("\x80", 100) == fffd);                                   // a lone continuation
  CHECK(valid_utf8("\xc3", 100) == fffd);                                   // cut short
  CHECK(valid_utf8("\xc0\xaf", 100) == fffd + fffd);                        // overlong '/'
  CHECK(valid_utf8("\xe0\x80\xaf", 100) == fffd + fffd + fffd);             // overlong, 3 bytes
  CHECK(valid_utf8("\xed\xa0\x80", 100) == fffd + fffd + fffd);             // a surrogate
  CHECK(valid_utf8("\xf4\x90\x80\x80", 100) == fffd + fffd + fffd + fffd);  // over U+10FFFF
  CHECK(valid_utf8("ab\xe2\x82\xac", 4) == "ab");                           // not half a character
  CHECK(valid_utf8("ab\xe2\x82\xac", 5) == "ab\xe2\x82\xac");
  CHECK(valid_utf8("a\xff", 3) == "a");  // nor half a replacement
}

}  // namespace
}  // namespace lf
