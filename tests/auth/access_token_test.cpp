#include "auth/access_token.h"

#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <array>
#include <fstream>

#include "common/error.h"
#include "testing/testing.h"

namespace lf::auth {
namespace {

constexpr std::int64_t kNow = 1'800'000'000;  // 2027-01-15T08:00:00Z

Claims alice() {
  return {.subject = "alice",
          .datasets = {"knights"},
          .rights = parse_rights("read,render"),
          .expiry_s = kNow + 3600};
}

// `token` with the part after its `index`-th dot (0: the prefix) replaced by `part`.
std::string with_part(const std::string& token, int index, const std::string& part) {
  std::size_t begin = 0;
  for (int i = 0; i < index; ++i) begin = token.find('.', begin) + 1;
  const std::size_t end = token.find('.', begin);
  return token.substr(0, begin) + part + (end == std::string::npos ? "" : token.substr(end));
}

TEST_CASE("a minted token verifies to its claims") {
  const std::string token = mint(alice(), "s3cret");
  CHECK(token.starts_with("lf1."));
  CHECK(is_signed_token(token));
  CHECK(token.find_first_of("+/= ") == std::string::npos);
  const Verified v = verify(token, "s3cret", kNow);
  REQUIRE_MESSAGE(v.claims, v.refusal);
  CHECK(*v.claims == alice());
  CHECK(v.claims->allows(Right::kRead));
  CHECK(v.claims->allows(Right::kRender));
  CHECK_FALSE(v.claims->allows(Right::kStats));
  CHECK(v.claims->allows_dataset("knights"));
  CHECK_FALSE(v.claims->allows_dataset("bunny"));
}

TEST_CASE("a star allows every dataset") {
  Claims c = alice();
  c.datasets = {"*"};
  const Verified v = verify(mint(c, "k"), "k", kNow);
  REQUIRE(v.claims);
  CHECK(v.claims->allows_dataset("anything"));
}

TEST_CASE("a token signed with another secret is refused") {
  const Verified v = verify(mint(alice(), "s3cret"), "other", kNow);
  CHECK_FALSE(v.claims);
  CHECK(v.refusal == "bad token signature (not signed with this server's secret)");
}

TEST_CASE("a tampered payload or signature is refused") {
  const std::string token = mint(alice(), "s3cret");
  Claims more = alice();
  more.rights = parse_rights("read,render,stats");
  const std::string other = mint(more, "elsewhere");
  // The claims of another token (more rights) under this token's signature.
  const std::string payload = other.substr(4, other.rfind('.') - 4);
  CHECK(verify(with_part(token, 1, payload), "s3cret", kNow).refusal.starts_with("bad token"));
  // One changed character of the signature.
  std::string bad_signature = token;
  bad_signature.back() = bad_signature.back() == 'A' ? 'B' : 'A';
  CHECK(verify(bad_signature, "s3cret", kNow).refusal.starts_with("bad token signature"));
  // A signature cut short.
  CHECK(verify(token.substr(0, token.size() - 4), "s3cret", kNow)
            .refusal.starts_with("bad token signature"));
}

TEST_CASE("an expired token is refused saying when it expired") {
  const std::string token = mint(alice(), "s3cret");
  CHECK(verify(token, "s3cret", kNow + 3599).claims);
  const Verified v = verify(token, "s3cret", kNow + 3600);
  CHECK_FALSE(v.claims);
  CHECK(v.refusal == "token for alice expired at 2027-01-15T09:00:00Z");
}

TEST_CASE("malformed tokens are refused as malformed") {
  CHECK(verify("", "k", kNow).refusal == "malformed token: it does not start with lf1.");
  CHECK(verify("sesame", "k", kNow).refusal == "malformed token: it does not start with lf1.");
  CHECK(verify("lf1.abc", "k", kNow).refusal == "malformed token: no signature part");
  CHECK(verify("lf1.ab*c.def", "k", kNow).refusal == "malformed token: not base64url");
  CHECK(verify("lf1.abcde.def", "k", kNow).refusal == "malformed token: not base64url");
}

// Claims signed as mint() signs them, whatever they hold: what only the secret's holder can make.
std::string signed_token(const std::string& json, const std::string& secret) {
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  const auto b64 = [&](const std::string& bytes) {
    std::string out;
    std::uint32_t bits = 0;
    int count = 0;
    for (const char ch : bytes) {
      bits = (bits << 8) | static_cast<std::uint8_t>(ch);
      count += 8;
      while (count >= 6) out += alphabet[(bits >> (count -= 6)) & 63];
    }
    if (count > 0) out += alphabet[(bits << (6 - count)) & 63];
    return out;
  };
  const std::string signed_part = "lf1." + b64(json);
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int length = 0;
  HMAC(EVP_sha256(), secret.data(), static_cast<int>(secret.size()),
       reinterpret_cast<const unsigned char*>(signed_part.data()), signed_part.size(), md.data(),
       &length);
  return signed_part + "." + b64(std::string(reinterpret_cast<const char*>(md.data()), length));
}

TEST_CASE("the token format is the documented one") {
  const std::string json =
      R"({"datasets":["knights"],"exp":1800003600,"rights":["read","render"],"sub":"alice"})";
  CHECK(mint(alice(), "s3cret") == signed_token(json, "s3cret"));
}

TEST_CASE("signed claims that are not a token's are refused as malformed") {
  const auto refusal = [](const std::string& json) {
    return verify(signed_token(json, "k"), "k", kNow).refusal;
  };
  CHECK(refusal("not json") == "malformed token: claims are not JSON");
  CHECK(refusal("[]") == "malformed token: claims are not JSON");
  CHECK(refusal(R"({"exp":1,"datasets":[],"rights":[]})") == "malformed token: no subject (sub)");
  CHECK(refusal(R"({"sub":"a","exp":"x","datasets":[],"rights":[]})") ==
        "malformed token: no expiry (exp)");
  CHECK(refusal(R"({"sub":"a","exp":1,"rights":[]})") ==
        "malformed token: no dataset list (datasets)");
  CHECK(refusal(R"({"sub":"a","exp":1,"datasets":[3],"rights":[]})") ==
        "malformed token: a dataset that is not a string");
  CHECK(refusal(R"({"sub":"a","exp":1,"datasets":[]})") ==
        "malformed token: no rights list (rights)");
  CHECK(refusal(R"({"sub":"a","exp":1900000000,"datasets":[],"rights":["write"]})") ==
        R"(malformed token: unknown right "write")");
}

TEST_CASE("rights parse from a comma list and print back") {
  CHECK(parse_rights("read") == static_cast<Rights>(Right::kRead));
  CHECK(rights_string(parse_rights("stats, render,read")) == "read,render,stats");
  CHECK(rights_string(parse_rights("read,render,control,stats")) == "read,render,control,stats");
  CHECK_THROWS_WITH_AS(parse_rights("read,write"),
                       "unknown right \"write\" (rights are read, render, control, stats)", Error);
  CHECK_THROWS_WITH_AS(parse_rights(""), doctest::Contains("no rights given"), Error);
}

TEST_CASE("durations take s, m, h and d") {
  CHECK(parse_duration_s("90") == 90);
  CHECK(parse_duration_s("90s") == 90);
  CHECK(parse_duration_s("15m") == 900);
  CHECK(parse_duration_s("8h") == 8 * 3600);
  CHECK(parse_duration_s("2d") == 2 * 86400);
  for (const char* bad : {"", "h", "0h", "-1h", "8x", "8 h", "1.5h"}) {
    CAPTURE(bad);
    CHECK_THROWS_WITH_AS(parse_duration_s(bad), doctest::Contains("bad duration"), Error);
  }
}

TEST_CASE("minting needs a subject and a secret") {
  Claims c = alice();
  CHECK_THROWS_WITH_AS(mint(c, ""), "the token secret is empty", Error);
  c.subject.clear();
  CHECK_THROWS_WITH_AS(mint(c, "k"), "a token needs a subject", Error);
}

TEST_CASE("secret and token files are trimmed, and must not be empty") {
  const testing::TempDir dir;
  std::ofstream(dir / "secret") << "  s3cret\n";
  std::ofstream(dir / "token") << mint(alice(), "s3cret") << "\n";
  std::ofstream(dir / "empty") << " \n";
  CHECK(read_secret_file(dir / "secret") == "s3cret");
  CHECK(verify(read_token_file(dir / "token"), "s3cret", kNow).claims);
  CHECK_THROWS_WITH_AS(read_secret_file(dir / "empty"), doctest::Contains("is empty"), Error);
  CHECK_THROWS_WITH_AS(read_token_file(dir / "empty"), doctest::Contains("is empty"), Error);
  CHECK_THROWS_WITH_AS(read_secret_file(dir / "absent"), doctest::Contains("token secret file"),
                       Error);
}

}  // namespace
}  // namespace lf::auth
