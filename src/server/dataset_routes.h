// Internal to src/server: the datasets over plain HTTP, as pure functions of the request (no
// sockets). Stored tiles never change, so they are served at stable URLs with a strong ETag and
// `Cache-Control: immutable`: a proxy cache (nginx) or a CDN in front of the HTTP listener then
// serves on-demand and local clients without reaching lfserver. docs/operations.md has the URLs.
//
//   GET /datasets                                   the datasets served, JSON (revalidated)
//   GET /datasets/NAME/manifest.json                a dataset's manifest (revalidated)
//   GET /datasets/NAME/cameras/J/K/tiles/R/C[?v=V]  tile (R, C) of camera (j, k), as stored
//                                                   (convert::tile_url_path() makes them)
//
// A tile's ETag is its CRC-32 and the dataset's version (Dataset::version()), so it changes when
// the dataset behind a name is replaced; a client that puts the version in the URL (?v=) never
// gets another version's tile from a cache (a mismatch is a 404 here).
#pragma once

#include <string>
#include <string_view>

#include "server/catalog.h"
#include "server/http_routes.h"

namespace lf::server {

inline constexpr std::string_view kDatasetsPath = "/datasets";

// The dataset a path at or below /datasets names (its first segment, percent-decoded): "" for
// /datasets itself or a malformed path.
std::string dataset_of_path(std::string_view path);

// A request whose path is /datasets or below it. GET and HEAD; 404 naming what does not exist,
// 400 for a malformed path, 304 for a matching If-None-Match, 206 for one satisfiable byte range
// (416 otherwise; several ranges get the whole tile).
HttpResponse answer_dataset(const HttpRequest& request, const Catalog& catalog,
                            const std::string& server_name);

}  // namespace lf::server
