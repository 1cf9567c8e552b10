// Signed access tokens: who (a subject), what (datasets and rights) and until when (an expiry),
// signed with HMAC-SHA256 under a server secret. A token is
//   lf1.<base64url(JSON claims)>.<base64url(HMAC-SHA256(secret, "lf1." + claims part))>
// with claims {"sub": "alice", "datasets": ["knights"], "rights": ["read", "render"],
// "exp": <Unix seconds>}. Clients present it as an opaque string (HELLO's access_token,
// HTTP's Authorization: Bearer); the server verifies it (docs/operations.md, "Access tokens").
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace lf::auth {

// What a token allows; a token holds a set of them.
enum class Right : std::uint8_t {
  kRead = 1,     // datasets: their list, metadata, images, tiles and streams
  kRender = 2,   // RENDER
  kControl = 4,  // rooms (not yet served)
  kStats = 8,    // GET_STATS, /metrics
};
using Rights = std::uint8_t;

const char* name_of(Right right);
// "read,render" as rights; throws lf::Error naming an unknown one, or for an empty list.
Rights parse_rights(std::string_view list);
// The rights as "read,render" (in the order of Right).
std::string rights_string(Rights rights);

struct Claims {
  std::string subject;
  std::vector<std::string> datasets;  // "*" allows every dataset
  Rights rights = 0;
  std::int64_t expiry_s = 0;  // Unix seconds: valid while now < expiry_s

  bool allows(Right right) const { return (rights & static_cast<Rights>(right)) != 0; }
  bool allows_dataset(std::string_view name) const;
  friend bool operator==(const Claims&, const Claims&) = default;
};

// The signed token of `claims`; throws lf::Error for an empty subject or secret.
std::string mint(const Claims& claims, std::string_view secret);

// A verified token's claims, or why it is refused ("malformed token: ...", "bad token signature",
// "token for alice expired at 2026-12-20T10:00:00Z").
struct Verified {
  std::optional<Claims> claims;
  std::string refusal;
};
Verified verify(std::string_view token, std::string_view secret, std::int64_t now_s);

// Whether a string is shaped like a signed token (its "lf1." prefix).
bool is_signed_token(std::string_view token);

// Seconds from "90s", "15m", "8h", "2d" (or plain seconds); throws lf::Error otherwise.
std::int64_t parse_duration_s(std::string_view text);

// The current time, Unix seconds.
std::int64_t unix_now_s();
// A Unix time as ISO 8601 UTC ("2026-12-20T10:00:00Z").
std::string format_utc(std::int64_t unix_s);

// The secret in a file (surrounding whitespace trimmed); throws lf::Error naming the file when
// it cannot be read or is empty.
std::string read_secret_file(const std::filesystem::path& path);

// A token in a file (as lfloadgen --token-file reads it), whitespace trimmed; throws lf::Error
// naming the file when it cannot be read or is empty.
std::string read_token_file(const std::filesystem::path& path);

}  // namespace lf::auth
