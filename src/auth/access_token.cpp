#include "auth/access_token.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <array>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"

namespace lf::auth {
namespace {

constexpr std::string_view kPrefix = "lf1.";
constexpr std::array kRights{Right::kRead, Right::kRender, Right::kControl, Right::kStats};
constexpr std::string_view kAlphabet =
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

// Base64url without padding (RFC 4648, section 5).
std::string base64url(std::string_view bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::uint32_t bits = 0;
  int count = 0;
  for (const char ch : bytes) {
    bits = (bits << 8) | static_cast<std::uint8_t>(ch);
    count += 8;
    while (count >= 6) {
      count -= 6;
      out += kAlphabet[(bits >> count) & 63];
    }
  }
  if (count > 0) out += kAlphabet[(bits << (6 - count)) & 63];
  return out;
}

// The bytes of base64url text, or nothing for a character outside the alphabet or a length no
// encoding has.
std::optional<std::string> from_base64url(std::string_view text) {
  if (text.size() % 4 == 1) return std::nullopt;
  std::string out;
  std::uint32_t bits = 0;
  int count = 0;
  for (const char ch : text) {
    const std::size_t value = kAlphabet.find(ch);
    if (value == std::string_view::npos) return std::nullopt;
    bits = (bits << 6) | static_cast<std::uint32_t>(value);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out += static_cast<char>((bits >> count) & 0xff);
    }
  }
  return out;
}

std::string hmac_sha256(std::string_view secret, std::string_view data) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int length = 0;
  if (HMAC(EVP_sha256(), secret.data(), static_cast<int>(secret.size()),
           reinterpret_cast<const unsigned char*>(data.data()), data.size(), md.data(),
           &length) == nullptr) {
    throw Error("HMAC-SHA256 failed");
  }
  return std::string(reinterpret_cast<const char*>(md.data()), length);
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t\r\n") - first + 1);
}

std::optional<Right> right_named(std::string_view name) {
  for (const Right r : kRights) {
    if (name == name_of(r)) return r;
  }
  return std::nullopt;
}

Verified refused(std::string why) {
  return {std::nullopt, std::move(why)};
}

// The claims of a verified payload, or why they are unusable.
Verified claims_of(const std::string& json_text) {
  const nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return refused("malformed token: claims are not JSON");
  Claims c;
  if (!j.contains("sub") || !j["sub"].is_string() || j["sub"].get<std::string>().empty())
    return refused("malformed token: no subject (sub)");
  c.subject = j["sub"].get<std::string>();
  if (!j.contains("exp") || !j["exp"].is_number_integer())
    return refused("malformed token: no expiry (exp)");
  c.expiry_s = j["exp"].get<std::int64_t>();
  if (!j.contains("datasets") || !j["datasets"].is_array())
    return refused("malformed token: no dataset list (datasets)");
  for (const auto& d : j["datasets"]) {
    if (!d.is_string()) return refused("malformed token: a dataset that is not a string");
    c.datasets.push_back(d.get<std::string>());
  }
  if (!j.contains("rights") || !j["rights"].is_array())
    return refused("malformed token: no rights list (rights)");
  for (const auto& r : j["rights"]) {
    const std::optional<Right> right =
        r.is_string() ? right_named(r.get<std::string>()) : std::nullopt;
    if (!right) return refused("malformed token: unknown right " + r.dump());
    c.rights |= static_cast<Rights>(*right);
  }
  return {std::move(c), {}};
}

}  // namespace

const char* name_of(Right right) {
  switch (right) {
    case Right::kRead:
      return "read";
    case Right::kRender:
      return "render";
    case Right::kControl:
      return "control";
    case Right::kStats:
      return "stats";
  }
  return "?";
}

Rights parse_rights(std::string_view list) {
  if (trim(list).empty()) throw Error("no rights given (rights are read, render, control, stats)");
  Rights rights = 0;
  for (const std::string& name : parse_list(list)) {
    const std::optional<Right> right = right_named(name);
    if (!right) {
      throw Error("unknown right \"" + name + "\" (rights are read, render, control, stats)");
    }
    rights |= static_cast<Rights>(*right);
  }
  return rights;
}

std::string rights_string(Rights rights) {
  std::string out;
  for (const Right r : kRights) {
    if ((rights & static_cast<Rights>(r)) == 0) continue;
    if (!out.empty()) out += ',';
    out += name_of(r);
  }
  return out;
}

bool Claims::allows_dataset(std::string_view name) const {
  for (const std::string& d : datasets) {
    if (d == "*" || d == name) return true;
  }
  return false;
}

std::string mint(const Claims& claims, std::string_view secret) {
  if (secret.empty()) throw Error("the token secret is empty");
  if (claims.subject.empty()) throw Error("a token needs a subject");
  nlohmann::json rights = nlohmann::json::array();
  for (const Right r : kRights) {
    if (claims.allows(r)) rights.push_back(name_of(r));
  }
  const nlohmann::json j{{"sub", claims.subject},
                         {"datasets", claims.datasets},
                         {"rights", rights},
                         {"exp", claims.expiry_s}};
  const std::string signed_part = std::string(kPrefix) + base64url(j.dump());
  return signed_part + "." + base64url(hmac_sha256(secret, signed_part));
}

bool is_signed_token(std::string_view token) {
  return token.starts_with(kPrefix);
}

Verified verify(std::string_view token, std::string_view secret, std::int64_t now_s) {
  if (!is_signed_token(token)) return refused("malformed token: it does not start with lf1.");
  const std::size_t dot = token.rfind('.');
  if (dot < kPrefix.size()) return refused("malformed token: no signature part");
  const std::string_view signed_part = token.substr(0, dot);
  const std::optional<std::string> signature = from_base64url(token.substr(dot + 1));
  const std::optional<std::string> payload = from_base64url(signed_part.substr(kPrefix.size()));
  if (!signature || !payload) return refused("malformed token: not base64url");
  // The signature is checked before the claims are read: unsigned bytes are never parsed.
  const std::string expected = hmac_sha256(secret, signed_part);
  if (signature->size() != expected.size() ||
      CRYPTO_memcmp(signature->data(), expected.data(), expected.size()) != 0) {
    return refused("bad token signature (not signed with this server's secret)");
  }
  Verified v = claims_of(*payload);
  if (v.claims && now_s >= v.claims->expiry_s) {
    return refused("token for " + v.claims->subject + " expired at " +
                   format_utc(v.claims->expiry_s));
  }
  return v;
}

std::int64_t parse_duration_s(std::string_view text) {
  const std::string bad = "bad duration \"" + std::string(text) +
                          "\" (a positive number with s, m, h or d: 90s, 15m, 8h, 2d)";
  std::int64_t unit = 1;
  std::string_view digits = text;
  if (!text.empty()) {
    constexpr std::string_view kUnits = "smhd";
    constexpr std::array<std::int64_t, 4> kSeconds{1, 60, 3600, 86400};
    if (const std::size_t u = kUnits.find(text.back()); u != std::string_view::npos) {
      unit = kSeconds[u];
      digits.remove_suffix(1);
    }
  }
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (digits.empty() || ec != std::errc{} || end != digits.data() + digits.size() || value <= 0 ||
      value > std::int64_t{1} << 40) {
    throw Error(bad);
  }
  return value * unit;
}

std::int64_t unix_now_s() {
  return std::chrono::duration_cast<std::chrono::seconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string format_utc(std::int64_t unix_s) {
  const std::time_t t = static_cast<std::time_t>(unix_s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::array<char, 32> text{};
  std::strftime(text.data(), text.size(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text.data();
}

std::string read_secret_file(const std::filesystem::path& path) {
  std::string text;
  try {
    text = read_text_file(path);
  } catch (const Error& e) {
    throw Error("token secret file: " + std::string(e.what()));
  }
  const std::string_view secret = trim(text);
  if (secret.empty()) throw Error("token secret file " + path.string() + " is empty");
  return std::string(secret);
}

std::string read_token_file(const std::filesystem::path& path) {
  std::string text;
  try {
    text = read_text_file(path);
  } catch (const Error& e) {
    throw Error("token file: " + std::string(e.what()));
  }
  const std::string_view token = trim(text);
  if (token.empty()) throw Error("token file " + path.string() + " is empty");
  return std::string(token);
}

}  // namespace lf::auth
