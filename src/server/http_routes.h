// Internal to src/server: what the HTTP listener answers, as pure functions of the request (no
// sockets, so they are unit-tested alone): the viewer's static files, the checks on a WebSocket
// upgrade, and the error responses.
#pragma once

#include <boost/beast/http/message.hpp>
#include <boost/beast/http/status.hpp>
#include <boost/beast/http/string_body.hpp>
#include <string>
#include <vector>

#include "server/static_files.h"

namespace lf::server {

using HttpRequest = boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse = boost::beast::http::response<boost::beast::http::string_body>;

// Where the protocol's WebSocket is.
inline constexpr const char* kWebSocketPath = "/ws";

// GET or HEAD of a static file ("/" is /index.html), with ETag and Cache-Control, 304 for a
// matching If-None-Match; 404 for anything else, 405 for other methods, 426 for /ws without
// an upgrade.
HttpResponse answer(const HttpRequest& request, const StaticFiles& files,
                    const std::string& server_name);

// An error response with a one-line text body.
HttpResponse error_response(boost::beast::http::status status, const std::string& text,
                            const HttpRequest& request, const std::string& server_name);

// Why a WebSocket upgrade's Origin is refused, or "" when it may connect. No Origin (not a
// browser) may; otherwise the Origin must be one of `allowed` ("*" allows any), or, when
// `allowed` is empty, the page's own origin (http://<Host>).
std::string origin_refusal(const HttpRequest& request, const std::vector<std::string>& allowed);

}  // namespace lf::server
