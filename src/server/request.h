// Internal to src/server: what every request handler knows of its request besides the message,
// and the check of what a signed token allows, shared by the handlers of every message.
#pragma once

#include <chrono>
#include <cstdint>
#include <string_view>

#include "auth/access_token.h"
#include "render/geometry.h"
#include "render/scheme.h"

namespace lf::server {

class Connection;

struct Request {
  std::uint32_t id = 0;
  std::uint16_t flags = 0;
  std::chrono::steady_clock::time_point arrival;
};

// The rights a request needs, and the dataset it names (none: it names none). Every handled
// message declares one (handlers.cpp: a new message without it does not compile).
struct Need {
  auth::Rights rights = 0;  // none: any admitted client may
  std::string_view dataset;
};
constexpr auth::Rights rights_of(auth::Right right) {
  return static_cast<auth::Rights>(right);
}

// Whether the connection's token allows what `need` says; answers request `r` when not:
// FORBIDDEN for a missing right or dataset, UNAUTHORIZED (fatal) once the token has expired.
bool permitted(Connection& c, const Request& r, const Need& need);

// Whether a frame of `width` x `height` fits the server's max-frame-pixels; answers OUT_OF_RANGE
// naming the limit when not.
bool frame_size_allowed(Connection& c, const Request& r, int width, int height);
// Whether `viewer` can see the slab of `geometry`; answers INVALID_VIEWPOINT with the reason
// when not.
bool viewer_valid(Connection& c, const Request& r, const SlabGeometry& geometry,
                  const Viewer& viewer);
// Whether frames of `scheme` can be rendered from catalog dataset `index`: always for the plane
// schemes; the depth-corrected one needs the dataset's depth maps and its light field held whole
// (OUT_OF_RANGE saying which is missing), and answers a non-fatal BUSY while the whole is still
// being decoded.
bool scheme_available(Connection& c, const Request& r, int index, Scheme scheme);

}  // namespace lf::server
