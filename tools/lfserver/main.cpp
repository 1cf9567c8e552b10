// lfserver: the light field server daemon. Options come from the command line and from a
// config file (configs/server.ini documents every one); the command line wins.
// `lfserver token ...` mints a signed access token instead (docs/operations.md, "Access tokens").
#include <spdlog/spdlog.h>

#include <fstream>
#include <iostream>

#include "auth/access_token.h"
#include "cli/cli.h"
#include "common/error.h"
#include "common/file_io.h"
#include "protocol/messages.h"
#include "server/server.h"

namespace po = boost::program_options;

namespace lf {
namespace {

po::options_description server_options(ServerConfig& c, std::vector<std::string>& datasets) {
  po::options_description o("server options (also valid as key = value lines in --config)");
  auto add = o.add_options();
  add("dataset,d", po::value<std::vector<std::string>>(&datasets),
      "dataset directory to serve (repeatable); served under its directory name");
  add("partition-map", po::value<std::string>(),
      "JSON file saying which servers hold which camera ranges of datasets split over several "
      "(lfgen split; configs/partition.example.json); a served part needs an entry");
  add("listen", po::value<std::string>(&c.listen_address)->default_value(c.listen_address),
      "address to listen on");
  add("port,p", po::value<std::uint16_t>(&c.port)->default_value(c.port),
      "TCP port; 0 picks a free one (see --port-file)");
  add("http-port", po::value<int>(&c.http_port)->default_value(c.http_port),
      "HTTP port of the browser viewer and its WebSocket (docs/protocol.md); negative: off, 0: a "
      "free one (see --http-port-file)");
  add("web-root", po::value<std::string>(),
      "the viewer's files (default: web/ beside the programs; where there is none, the HTTP "
      "listener serves the datasets, /metrics and the WebSocket only)");
  add("allowed-origin", po::value<std::vector<std::string>>(&c.allowed_origins),
      "a page origin (http://host:port) whose scripts may open the WebSocket (repeatable; '*': "
      "any); none: only the viewer's own page");
  add("max-http-request-bytes",
      po::value<std::size_t>(&c.max_http_request_bytes)->default_value(c.max_http_request_bytes),
      "largest HTTP request head, and body; larger requests get 431 or 413");
  cli::add_threads_option(o, &c.threads, "event loops, one thread each; 0: one per core");
  add("max-connections", po::value<int>(&c.max_connections)->default_value(c.max_connections),
      "connections beyond this are refused with a BUSY error");
  add("max-connections-per-subject",
      po::value<int>(&c.max_connections_per_subject)->default_value(c.max_connections_per_subject),
      "connections one subject (a signed token's subject, else the client's address) may have "
      "open; beyond it HELLO gets a BUSY error; 0: no limit");
  add("renders-per-second-per-subject",
      po::value<double>(&c.renders_per_second_per_subject)
          ->default_value(c.renders_per_second_per_subject),
      "RENDERs (and room moves) one subject may ask for per second, on average; beyond it a "
      "BUSY error says when to retry; 0: no limit");
  add("render-burst", po::value<double>(&c.render_burst)->default_value(c.render_burst),
      "renders a subject may ask for at once within its rate (the token bucket's size); 0: the "
      "rate, at least 1");
  add("max-request-bytes",
      po::value<std::uint32_t>(&c.max_request_bytes)->default_value(c.max_request_bytes),
      "largest request payload; larger frames close the connection");
  add("max-in-flight", po::value<int>(&c.max_in_flight)->default_value(c.max_in_flight),
      "requests a connection may have outstanding before the server stops reading from it");
  add("max-queued-bytes",
      po::value<std::size_t>(&c.max_queued_bytes)->default_value(c.max_queued_bytes),
      "reply bytes queued for a connection before the server stops reading from it (counting "
      "renders in progress at their raw size)");
  add("max-frame-pixels",
      po::value<std::uint64_t>(&c.max_frame_pixels)->default_value(c.max_frame_pixels),
      "largest RENDER (width x height) accepted; larger ones get OUT_OF_RANGE");
  add("jpeg-dct", po::value<std::string>()->default_value(to_string(c.jpeg_dct)),
      "forward DCT of RENDER's JPEG frames: accurate (libjpeg's islow) or fast (its ifast: "
      "under 3% off the encode with libjpeg-turbo's AVX2 code, for 0.06-0.11 dB of PSNR; "
      "docs/results.md, \"JPEG frames from YCbCr planes\")");
  add("idle-timeout", po::value<double>(&c.idle_timeout_s)->default_value(c.idle_timeout_s),
      "seconds without a request before a connection is closed");
  add("read-timeout", po::value<double>(&c.read_timeout_s)->default_value(c.read_timeout_s),
      "seconds a started frame may take to arrive (slow clients are dropped)");
  add("write-timeout", po::value<double>(&c.write_timeout_s)->default_value(c.write_timeout_s),
      "seconds a reply may take to drain to a client that does not read");
  add("cache-bytes", po::value<std::size_t>(&c.cache_bytes)->default_value(c.cache_bytes),
      "decoded tiles for rendering, one copy shared by all loops: the bound on every decoded "
      "byte the server holds (tiles, those being decoded, whole light fields). A light field "
      "whose decoded images take at most half of it is held whole (frames need no footprint); "
      "others keep their most recently used tiles. Exceeded only while frames in progress "
      "need more: by the tiles read since the oldest frame in progress began (one frame's "
      "footprint larger than it, or loops reading during each other's frames), until those "
      "frames end");
  add("access-token", po::value<std::string>(&c.access_token)->default_value(c.access_token),
      "if set, clients may present it in HELLO (or as HTTP's Authorization: Bearer) for every "
      "right; with --token-secret-file too, either it or a signed token is accepted");
  add("token-secret-file", po::value<std::string>(),
      "accept signed tokens (lfserver token) made with the secret in this file: clients must "
      "present one, and get what its rights and datasets allow");
  add("tls-cert", po::value<std::string>(),
      "serve the protocol's TCP port in TLS (1.2 and later) with this certificate chain (PEM); "
      "needs --tls-key");
  add("tls-key", po::value<std::string>(), "the TLS certificate's private key (PEM)");
  add("tls-client-ca", po::value<std::string>(),
      "require client certificates signed by a CA of this file (mutual TLS); a signed token must "
      "then name the certificate's common name as its subject");
  add("access-log", po::value<std::string>(&c.access_log)->default_value(c.access_log),
      "log every connection and request: '-' to stderr, or a file");
  add("stats-interval", po::value<double>(&c.stats_interval_s)->default_value(c.stats_interval_s),
      "seconds between stats lines; 0: none");
  add("shutdown-grace", po::value<double>(&c.shutdown_grace_s)->default_value(c.shutdown_grace_s),
      "seconds in-flight work may take after SIGINT/SIGTERM");
  add("verify", po::value<std::string>()->default_value("full"),
      "dataset checks at start-up: full (all checksums) or structure");
  cli::add_log_level_option(o);
  return o;
}

// The viewer's files where the build or an install puts them: web/ beside bin/, or the shared data
// folder of an install; "" when neither exists (validate() then says what to give).
std::filesystem::path installed_web_root() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const std::filesystem::path prefix = exe.parent_path().parent_path();
  for (const auto& candidate : {prefix / "web", prefix / "share" / "lightfield-serve" / "web"}) {
    if (std::filesystem::is_directory(candidate / "", ec)) return candidate;
  }
  return {};
}

// lfserver token: a signed token on stdout.
int token_main(int argc, const char* const* argv) {
  po::options_description o(
      "lfserver token --secret-file F --subject NAME --datasets A,B --rights R,S --ttl 8h\n\n"
      "Prints a signed access token for servers started with --token-secret-file F\n"
      "(docs/operations.md, \"Access tokens\").\n\noptions");
  auto add = o.add_options();
  add("help,h", "show this help");
  add("secret-file", po::value<std::string>()->required(), "the server's token secret");
  add("subject", po::value<std::string>()->required(), "who the token is for (logged)");
  add("datasets", po::value<std::string>()->default_value("*"),
      "datasets it allows, comma-separated; '*': every one");
  add("rights", po::value<std::string>()->required(),
      "what it allows, comma-separated: read (datasets: metadata, images, tiles, streams), "
      "render, control (rooms), stats (GET_STATS, /metrics)");
  add("ttl", po::value<std::string>()->default_value("8h"),
      "how long it is valid: seconds, or a number with s, m, h or d");
  po::variables_map vm;
  if (!cli::parse(argc, argv, o, vm)) return 0;
  auth::Claims claims;
  claims.subject = vm["subject"].as<std::string>();
  if (claims.subject.empty()) throw cli::UsageError("--subject must not be empty");
  std::string_view list = vm["datasets"].as<std::string>();
  while (!list.empty()) {
    const std::size_t comma = list.find(',');
    const std::string_view name = list.substr(0, comma);
    if (name.empty()) throw cli::UsageError("--datasets: an empty dataset name");
    claims.datasets.emplace_back(name);
    list = comma == std::string_view::npos ? std::string_view() : list.substr(comma + 1);
  }
  if (claims.datasets.empty()) throw cli::UsageError("--datasets: no dataset given ('*': all)");
  try {
    claims.rights = auth::parse_rights(vm["rights"].as<std::string>());
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--rights: ") + e.what());
  }
  std::int64_t ttl_s = 0;
  try {
    ttl_s = auth::parse_duration_s(vm["ttl"].as<std::string>());
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--ttl: ") + e.what());
  }
  claims.expiry_s = auth::unix_now_s() + ttl_s;
  const std::string secret = auth::read_secret_file(vm["secret-file"].as<std::string>());
  const std::string token = auth::mint(claims, secret);
  if (token.size() > protocol::kMaxTokenBytes) {
    throw cli::UsageError("the token would take " + std::to_string(token.size()) +
                          " bytes, over HELLO's " + std::to_string(protocol::kMaxTokenBytes) +
                          ": name fewer datasets, or '*'");
  }
  std::cout << token << "\n";
  std::cerr << "token for " << claims.subject << ": rights " << auth::rights_string(claims.rights)
            << ", expires " << auth::format_utc(claims.expiry_s) << "\n";
  return 0;
}

int lfserver_main(int argc, const char* const* argv) {
  ServerConfig config;
  std::vector<std::string> datasets;
  po::options_description general(
      "lfserver [options]\nlfserver token --secret-file F --subject NAME --rights R,S ... "
      "(lfserver token --help)\n\nServes light field datasets to lfloadgen and other clients "
      "(docs/protocol.md); `token` mints a signed access token for --token-secret-file.\n\n"
      "general");
  auto add = general.add_options();
  add("help,h", "show this help");
  add("config,c", po::value<std::string>(), "read options from this file (configs/server.ini)");
  add("port-file", po::value<std::string>(), "write the bound port to this file once listening");
  add("http-port-file", po::value<std::string>(),
      "write the bound HTTP port to this file once listening");
  po::options_description serving = server_options(config, datasets);
  po::options_description all;
  all.add(general).add(serving);

  po::variables_map vm;
  if (!cli::parse(argc, argv, all, vm)) return 0;
  if (vm.count("config")) {
    const std::string path = vm["config"].as<std::string>();
    std::ifstream in(path);
    if (!in) throw cli::UsageError("cannot read config file " + path);
    try {
      po::store(po::parse_config_file(in, serving, false), vm);  // unknown keys are errors
    } catch (const po::error& e) {
      throw cli::UsageError(path + ": " + e.what());
    }
    po::notify(vm);
  }
  cli::setup_logging(vm);
  for (const auto& d : datasets) config.datasets.emplace_back(d);
  if (vm.count("token-secret-file"))
    config.token_secret_file = vm["token-secret-file"].as<std::string>();
  if (vm.count("tls-cert")) config.tls_certificate_file = vm["tls-cert"].as<std::string>();
  if (vm.count("tls-key")) config.tls_key_file = vm["tls-key"].as<std::string>();
  if (vm.count("tls-client-ca")) config.tls_client_ca_file = vm["tls-client-ca"].as<std::string>();
  if (vm.count("partition-map")) config.partition_map = vm["partition-map"].as<std::string>();
  if (vm.count("web-root")) {
    config.web_root = vm["web-root"].as<std::string>();
  } else if (config.http_port >= 0) {
    config.web_root = installed_web_root();
  }
  const std::string verify = vm["verify"].as<std::string>();
  if (verify != "full" && verify != "structure")
    throw cli::UsageError("--verify must be full or structure");
  config.verify = verify == "full" ? Verify::kFull : Verify::kStructure;
  try {
    config.jpeg_dct = parse_jpeg_dct(vm["jpeg-dct"].as<std::string>());
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--jpeg-dct: ") + e.what());
  }
  try {
    config.validate();
  } catch (const Error& e) {
    throw cli::UsageError(e.what());
  }
  spdlog::info("configuration:\n{}", config.describe());

  const long files = cli::raise_open_file_limit();
  if (files > 0 && files < config.max_connections + 64) {
    spdlog::warn(
        "the open-file limit ({}) is below max-connections ({}): connections beyond it will fail",
        files, config.max_connections);
  }
  Server server(config);
  if (vm.count("port-file"))
    write_file_atomic(vm["port-file"].as<std::string>(), std::to_string(server.port()) + "\n");
  if (server.http_port() >= 0) {
    // A wildcard address is not one a browser can open: name this machine's loopback instead;
    // an IPv6 address goes in brackets.
    const std::string& address = config.listen_address;
    const bool wildcard = address == "0.0.0.0" || address == "::";
    const std::string host = wildcard                                 ? "127.0.0.1"
                             : address.find(':') != std::string::npos ? "[" + address + "]"
                                                                      : address;
    spdlog::info("viewer: open http://{}:{}/{}", host, server.http_port(),
                 wildcard ? " (listening on every address: this machine's name works too)" : "");
    if (vm.count("http-port-file")) {
      write_file_atomic(vm["http-port-file"].as<std::string>(),
                        std::to_string(server.http_port()) + "\n");
    }
  }
  server.run();
  return 0;
}

}  // namespace
}  // namespace lf

int main(int argc, char** argv) {
  if (argc >= 2 && std::string_view(argv[1]) == "token") {
    return lf::cli::run("lfserver token", [&] { return lf::token_main(argc - 1, argv + 1); });
  }
  return lf::cli::run("lfserver", [&] { return lf::lfserver_main(argc, argv); });
}
