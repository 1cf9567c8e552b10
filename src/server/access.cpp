#include "server/access.h"

namespace lf::server {
namespace {

Admission admitted(std::optional<auth::Claims> claims = std::nullopt) {
  return {true, std::move(claims), {}};
}
Admission refused(std::string why) {
  return {false, std::nullopt, std::move(why)};
}

}  // namespace

Admission AccessGate::admit(std::string_view token, std::int64_t now_s) const {
  if (open()) return admitted();
  if (!access_token_.empty() && token == access_token_) return admitted();
  if (token.empty()) return refused("an access token is required");
  if (!token_secret_.empty() && (access_token_.empty() || auth::is_signed_token(token))) {
    auth::Verified v = auth::verify(token, token_secret_, now_s);
    if (!v.claims) return refused(std::move(v.refusal));
    return admitted(std::move(v.claims));
  }
  return refused("wrong access token");
}

std::string forbidden(const auth::Claims& claims, auth::Right right, std::string_view dataset) {
  if (!claims.allows(right)) {
    return "token for " + claims.subject + " does not allow " + auth::name_of(right);
  }
  if (!dataset.empty() && !claims.allows_dataset(dataset)) {
    return "token for " + claims.subject + " does not allow dataset " + std::string(dataset);
  }
  return {};
}

}  // namespace lf::server
