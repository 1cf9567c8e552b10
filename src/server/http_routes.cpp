#include "server/http_routes.h"

#include <boost/beast/http/field.hpp>
#include <boost/beast/http/verb.hpp>
#include <boost/beast/version.hpp>

#include "server/dataset_routes.h"
#include "server/metrics.h"

namespace lf::server {

namespace http = boost::beast::http;

namespace {

// The path of a request target: without its query, "/" meaning the viewer's page.
std::string target_path(const HttpRequest& request) {
  std::string path(request.target().substr(0, request.target().find('?')));
  return path == "/" ? "/index.html" : path;
}

HttpResponse response(http::status status, const HttpRequest& request,
                      const std::string& server_name) {
  HttpResponse r(status, request.version());
  r.set(http::field::server, server_name);
  r.keep_alive(request.keep_alive());
  return r;
}

}  // namespace

HttpResponse error_response(http::status status, const std::string& text,
                            const HttpRequest& request, const std::string& server_name) {
  HttpResponse r = response(status, request, server_name);
  r.set(http::field::content_type, "text/plain; charset=utf-8");
  r.set(http::field::cache_control, "no-store");
  r.body() = text + "\n";
  r.prepare_payload();
  return r;
}

std::optional<HttpResponse> method_refusal(const HttpRequest& request,
                                           const std::string& server_name) {
  if (request.method() == http::verb::get || request.method() == http::verb::head) {
    return std::nullopt;
  }
  HttpResponse r = error_response(http::status::method_not_allowed,
                                  std::string(request.method_string()) + " is not allowed here",
                                  request, server_name);
  r.set(http::field::allow, "GET, HEAD");
  return r;
}

HttpResponse with_body(HttpResponse r, const HttpRequest& request, std::string body,
                       const std::string& content_type) {
  r.set(http::field::content_type, content_type);
  if (request.method() == http::verb::head) {
    r.content_length(body.size());
    return r;
  }
  r.body() = std::move(body);
  r.prepare_payload();
  return r;
}

HttpResponse answer(const HttpRequest& request, const StaticFiles& files,
                    const std::string& server_name) {
  const std::string path = target_path(request);
  if (auto refused = method_refusal(request, server_name)) return std::move(*refused);
  if (path == kWebSocketPath) {
    HttpResponse r = error_response(http::status::upgrade_required,
                                    "this is the protocol's WebSocket: connect with a WebSocket",
                                    request, server_name);
    r.set(http::field::upgrade, "websocket");
    return r;
  }
  if (files.count() == 0) {
    return error_response(http::status::not_found,
                          "this server has no viewer files (lfserver --web-root)", request,
                          server_name);
  }
  const StaticFile* file = files.find(path);
  if (file == nullptr) {
    return error_response(http::status::not_found, "no such file: " + path, request, server_name);
  }
  const bool unchanged = request[http::field::if_none_match] == file->etag;
  HttpResponse r =
      response(unchanged ? http::status::not_modified : http::status::ok, request, server_name);
  r.set(http::field::etag, file->etag);
  // The viewer's files change with the server's version under the same names: revalidate each
  // time (a 304 for unchanged ones).
  r.set(http::field::cache_control, "no-cache");
  if (unchanged) return r;
  return with_body(std::move(r), request, file->body, file->content_type);
}

std::optional<AccessRefusal> access_refusal(const HttpRequest& request, const AccessGate& gate,
                                            auth::Right right, std::string_view dataset,
                                            std::int64_t now_s) {
  if (gate.open()) return std::nullopt;
  constexpr std::string_view kBearer = "Bearer ";
  const auto header = request.find(http::field::authorization);
  const std::string_view value =
      header == request.end() ? std::string_view()
                              : std::string_view(header->value().data(), header->value().size());
  if (!value.starts_with(kBearer)) {
    return AccessRefusal{http::status::unauthorized,
                         "an access token is required (Authorization: Bearer)"};
  }
  const Admission admission = gate.admit(value.substr(kBearer.size()), now_s);
  if (!admission.admitted) return AccessRefusal{http::status::unauthorized, admission.refusal};
  if (!admission.claims) return std::nullopt;
  if (std::string why = forbidden(*admission.claims, right, dataset); !why.empty())
    return AccessRefusal{http::status::forbidden, std::move(why)};
  return std::nullopt;
}

HttpResponse route(const HttpRequest& request, const HttpSite& site) {
  const std::string_view target(request.target().data(), request.target().size());
  const std::string_view path = target.substr(0, target.find('?'));
  const bool metrics = path == kMetricsPath;
  const bool datasets = path == kDatasetsPath || path.substr(0, kDatasetsPath.size() + 1) ==
                                                     std::string(kDatasetsPath) + "/";
  if (!metrics && !datasets) return answer(request, site.files, site.server_name);
  const auth::Right right = metrics ? auth::Right::kStats : auth::Right::kRead;
  const std::string dataset = metrics ? std::string() : dataset_of_path(path);
  if (const auto refusal = access_refusal(request, site.gate, right, dataset, auth::unix_now_s())) {
    HttpResponse r = error_response(refusal->status, refusal->text, request, site.server_name);
    if (refusal->status == http::status::unauthorized)
      r.set(http::field::www_authenticate, "Bearer realm=\"" + site.server_name + "\"");
    return r;
  }
  if (datasets) return answer_dataset(request, site.catalog, site.server_name);
  if (auto refused = method_refusal(request, site.server_name)) return std::move(*refused);
  HttpResponse r = response(http::status::ok, request, site.server_name);
  r.set(http::field::cache_control, "no-store");
  return with_body(std::move(r), request, site.metrics_text(), kMetricsContentType);
}

std::string origin_refusal(const HttpRequest& request, const std::vector<std::string>& allowed,
                           bool tls) {
  const auto origin = request.find(http::field::origin);
  if (origin == request.end()) return {};
  const std::string value(origin->value());
  if (allowed.empty()) {
    const std::string own =
        (tls ? "https://" : "http://") + std::string(request[http::field::host]);
    if (value == own) return {};
    return "origin " + value + " is not this server's (" + own + "); list it in --allowed-origin";
  }
  for (const std::string& a : allowed) {
    if (a == "*" || a == value) return {};
  }
  return "origin " + value + " is not among the allowed origins";
}

}  // namespace lf::server
