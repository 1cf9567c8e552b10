// Internal to src/server: who may connect and what they may ask for. A server with neither an
// access token nor a token secret is open. With --access-token, that string admits with every
// right; with --token-secret-file, a signed token (auth/access_token.h) admits with its claims.
// With both, either is accepted.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "auth/access_token.h"

namespace lf::server {

struct Admission {
  bool admitted = false;
  std::optional<auth::Claims> claims;  // a signed token's; none: every right, every dataset
  std::string refusal;                 // why not admitted
};

class AccessGate {
 public:
  AccessGate() = default;
  AccessGate(std::string access_token, std::string token_secret)
      : access_token_(std::move(access_token)), token_secret_(std::move(token_secret)) {}

  bool open() const { return access_token_.empty() && token_secret_.empty(); }
  // A presented token ("" when none), checked at `now_s` (Unix seconds).
  Admission admit(std::string_view token, std::int64_t now_s) const;

 private:
  std::string access_token_;
  std::string token_secret_;
};

// Why `claims` do not cover a request needing `right` on `dataset` ("" when the request names
// no dataset), or "" when they do: "token for alice does not allow render", "token for alice
// does not allow dataset knights". Expiry is not looked at.
std::string forbidden(const auth::Claims& claims, auth::Right right, std::string_view dataset);

}  // namespace lf::server
