#include "common/crc32.h"

#include <string_view>

#include "testing/testing.h"

namespace lf {
namespace {

std::span<const std::uint8_t> bytes(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

TEST_CASE("crc32 matches the standard check value") {
  CHECK(crc32(bytes("123456789")) == 0xCBF43926u);
  CHECK(crc32(bytes("")) == 0u);
}

TEST_CASE("crc32_combine equals the CRC of the concatenation") {
  const std::string_view a = "light field ", b = "serve";
  CHECK(crc32_combine(crc32(bytes(a)), crc32(bytes(b)), b.size()) ==
        crc32(bytes("light field serve")));
}

}  // namespace
}  // namespace lf
