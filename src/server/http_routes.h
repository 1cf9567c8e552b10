// Internal to src/server: what the HTTP listener answers, as pure functions of the request (no
// sockets, so they are unit-tested alone): the viewer's static files, the datasets' tiles
// (dataset_routes.h), the metrics, the checks on a WebSocket upgrade, and the error responses.
#pragma once

#include <boost/beast/http/message.hpp>
#include <boost/beast/http/status.hpp>
#include <boost/beast/http/string_body.hpp>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/access.h"
#include "server/catalog.h"
#include "server/static_files.h"

namespace lf::server {

using HttpRequest = boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse = boost::beast::http::response<boost::beast::http::string_body>;

// Where the protocol's WebSocket is, and the metrics (metrics.h).
inline constexpr const char* kWebSocketPath = "/ws";
inline constexpr const char* kMetricsPath = "/metrics";

// What the listener serves.
struct HttpSite {
  const StaticFiles& files;
  const Catalog& catalog;
  const std::string& server_name;
  const AccessGate& gate;                     // open: the datasets and metrics are open
  std::function<std::string()> metrics_text;  // the body of /metrics
};

// Any request but a WebSocket upgrade: /metrics, /datasets and below it (which need
// `Authorization: Bearer <token>` when the server has an access token or a token secret: 401
// when the token is missing, wrong or expired, 403 when a signed token lacks the right, read for
// the datasets and stats for the metrics, or the dataset), else a static file (answer()).
HttpResponse route(const HttpRequest& request, const HttpSite& site);

// GET or HEAD of a static file ("/" is /index.html), with ETag and Cache-Control, 304 for a
// matching If-None-Match; 404 for anything else, 405 for other methods, 426 for /ws without
// an upgrade.
HttpResponse answer(const HttpRequest& request, const StaticFiles& files,
                    const std::string& server_name);

// 405 (with Allow) for a request that is neither GET nor HEAD, which are all the listener answers;
// nothing otherwise.
std::optional<HttpResponse> method_refusal(const HttpRequest& request,
                                           const std::string& server_name);

// `r` with a body of `content_type`, or for a HEAD request its length only.
HttpResponse with_body(HttpResponse r, const HttpRequest& request, std::string body,
                       const std::string& content_type);

// An error response with a one-line text body.
HttpResponse error_response(boost::beast::http::status status, const std::string& text,
                            const HttpRequest& request, const std::string& server_name);

// Why a WebSocket upgrade's Origin is refused, or "" when it may connect. No Origin (not a
// browser) may; otherwise the Origin must be one of `allowed` ("*" allows any), or, when
// `allowed` is empty, the page's own origin (http://<Host>, or https://<Host> when `tls`).
std::string origin_refusal(const HttpRequest& request, const std::vector<std::string>& allowed,
                           bool tls = false);

// Why a request's Authorization does not allow what it asks for (`right`, on `dataset` unless
// that is ""), as a 401 or 403 response's status and text; nothing when it does.
struct AccessRefusal {
  boost::beast::http::status status;
  std::string text;
};
std::optional<AccessRefusal> access_refusal(const HttpRequest& request, const AccessGate& gate,
                                            auth::Right right, std::string_view dataset,
                                            std::int64_t now_s);

}  // namespace lf::server
