// lfrelay: a TCP relay that adds a fixed one-way delay in each direction, for emulating a
// link's latency where the kernel has no netem (scripts/netem shapes the rate with tbf and puts
// this in front of the server). Bytes are forwarded in order; each chunk leaves `delay` after
// it arrived. On exit (SIGINT/SIGTERM) it prints the delay it actually added.
#include <spdlog/spdlog.h>

#include <utility>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <iostream>

#include "cli/cli.h"
#include "common/error.h"
#include "common/histogram.h"
#include "common/parse.h"

namespace po = boost::program_options;
namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;

namespace lf {
namespace {

struct Stats {
  LogHistogram late_us;  // per chunk: when its write started minus when it was due
  std::uint64_t bytes = 0;
  std::uint64_t connections = 0;
};

// One direction of one connection: read chunks, stamp them, send each when due.
class Pipe : public std::enable_shared_from_this<Pipe> {
 public:
  Pipe(std::shared_ptr<tcp::socket> from, std::shared_ptr<tcp::socket> to, Clock::duration delay,
       Stats& stats)
      : from_(std::move(from)),
        to_(std::move(to)),
        delay_(delay),
        stats_(stats),
        wake_(from_->get_executor()) {}

  void start() {
    asio::co_spawn(from_->get_executor(), reader(shared_from_this()), asio::detached);
    asio::co_spawn(from_->get_executor(), writer(shared_from_this()), asio::detached);
  }

 private:
  struct Chunk {
    Clock::time_point arrived;
    std::vector<std::uint8_t> bytes;
  };

  asio::awaitable<void> reader(std::shared_ptr<Pipe>) {
    error_code ec;
    while (true) {
      std::vector<std::uint8_t> buffer(64 * 1024);
      const std::size_t n = co_await from_->async_read_some(
          asio::buffer(buffer), asio::redirect_error(asio::use_awaitable, ec));
      if (ec) break;
      buffer.resize(n);
      queue_.push_back({Clock::now(), std::move(buffer)});
      wake_.cancel();
    }
    eof_ = true;
    wake_.cancel();
  }

  asio::awaitable<void> writer(std::shared_ptr<Pipe>) {
    error_code ec;
    while (true) {
      if (queue_.empty()) {
        if (eof_) break;
        wake_.expires_at(Clock::time_point::max());
        co_await wake_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
        continue;
      }
      const auto due = queue_.front().arrived + delay_;
      if (Clock::now() < due) {
        wake_.expires_at(due);
        co_await wake_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
        continue;
      }
      Chunk chunk = std::move(queue_.front());
      queue_.pop_front();
      stats_.late_us.record(static_cast<std::uint64_t>(
          std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - due).count()));
      co_await asio::async_write(*to_, asio::buffer(chunk.bytes),
                                 asio::redirect_error(asio::use_awaitable, ec));
      if (ec) break;
      stats_.bytes += chunk.bytes.size();
    }
    // Pass the end of stream on; the other direction carries on until it ends too.
    to_->shutdown(tcp::socket::shutdown_send, ec);
  }

  std::shared_ptr<tcp::socket> from_, to_;
  Clock::duration delay_;
  Stats& stats_;
  asio::steady_timer wake_;
  std::deque<Chunk> queue_;
  bool eof_ = false;
};

asio::awaitable<void> accept_loop(tcp::acceptor& acceptor, tcp::endpoint target,
                                  Clock::duration delay, Stats& stats) {
  error_code ec;
  while (acceptor.is_open()) {
    auto client = std::make_shared<tcp::socket>(acceptor.get_executor());
    co_await acceptor.async_accept(*client, asio::redirect_error(asio::use_awaitable, ec));
    if (ec) {
      if (!acceptor.is_open()) break;
      continue;
    }
    auto server = std::make_shared<tcp::socket>(acceptor.get_executor());
    co_await server->async_connect(target, asio::redirect_error(asio::use_awaitable, ec));
    if (ec) {
      spdlog::warn("cannot reach {}:{}: {}", target.address().to_string(), target.port(),
                   ec.message());
      continue;
    }
    client->set_option(tcp::no_delay(true), ec);
    server->set_option(tcp::no_delay(true), ec);
    ++stats.connections;
    std::make_shared<Pipe>(client, server, delay, stats)->start();
    std::make_shared<Pipe>(server, client, delay, stats)->start();
  }
}

tcp::endpoint parse_endpoint(const std::string& text, const char* what) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos)
    throw cli::UsageError(std::string(what) + " must be address:port");
  error_code ec;
  const auto address = asio::ip::make_address(text.substr(0, colon), ec);
  if (ec)
    throw cli::UsageError(std::string(what) + ": '" + text.substr(0, colon) +
                          "' is not an IP address");
  return {address, static_cast<std::uint16_t>(parse_int(text.substr(colon + 1), 1, 65535))};
}

int relay_main(int argc, const char* const* argv) {
  std::string listen, target;
  double delay_ms = 0;
  po::options_description options(
      "lfrelay --listen ADDR:PORT --target ADDR:PORT --delay-ms MS\n\n"
      "Forwards TCP connections, delaying the bytes in each direction by MS "
      "milliseconds.\n\noptions");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("listen", po::value<std::string>(&listen)->required(), "address:port to accept on");
  add("target", po::value<std::string>(&target)->required(), "address:port to forward to");
  add("delay-ms", po::value<double>(&delay_ms)->default_value(0),
      "one-way delay added in each direction");
  cli::add_log_level_option(options);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  cli::setup_logging(vm);
  if (!(delay_ms >= 0) || delay_ms > 60000) throw cli::UsageError("--delay-ms must be 0..60000");
  const tcp::endpoint from = parse_endpoint(listen, "--listen"),
                      to = parse_endpoint(target, "--target");
  asio::io_context io(1);
  tcp::acceptor acceptor(io);
  error_code ec;
  acceptor.open(from.protocol(), ec);
  if (!ec) acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor.bind(from, ec);
  if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw Error("cannot listen on " + listen + ": " + ec.message());
  Stats stats;
  const auto delay = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::milli>(delay_ms));
  asio::co_spawn(io, accept_loop(acceptor, to, delay, stats), asio::detached);
  asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](error_code, int) {
    acceptor.close(ec);
    io.stop();
  });
  spdlog::info("relaying {} -> {} with {} ms each way", listen, target, delay_ms);
  io.run();
  // Every chunk was held exactly the delay; past that it can only wait for the link (a full
  // socket buffer behind the rate limit) or for this process's turn on a CPU.
  std::cout << fmt::format(
      "lfrelay: {} connections, {:.1f} MB, each chunk held {:.3f} ms; then waited for the link or "
      "CPU: median "
      "{:.3f} ms, p99 {:.3f} ms\n",
      stats.connections, static_cast<double>(stats.bytes) / 1e6, delay_ms,
      static_cast<double>(stats.late_us.percentile(0.5)) / 1e3,
      static_cast<double>(stats.late_us.percentile(0.99)) / 1e3);
  return 0;
}

}  // namespace
}  // namespace lf

int main(int argc, char** argv) {
  return lf::cli::run("lfrelay", [&] { return lf::relay_main(argc, argv); });
}
