// An asynchronous protocol connection for clients (docs/protocol.md): connect and handshake,
// send requests with fresh ids, and await each request's replies by id while others are in
// flight (pipelining). Runs on one io_context thread; many connections can share one thread.
// With a ReconnectPolicy it survives a lost connection: it reconnects with exponential backoff
// and jitter, failing over to the next of its servers, and sends again every request that had
// no reply yet (every request a client sends is idempotent); a stream cut in the middle (a
// dataset download) is reported to its receiver, which resumes it.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "protocol/messages.h"

namespace lf::client {

// Connection failures, timeouts, protocol violations and parts that fail their CRC-32. Server
// ERROR replies are not exceptions: they arrive as replies.
class ClientError : public std::runtime_error {
 public:
  // kInterrupted: the connection was lost during this request's stream and re-established;
  // the replies received before the loss were delivered, the rest must be asked for again.
  enum class Kind { kConnect, kClosed, kTimeout, kProtocol, kChecksum, kInterrupted };
  ClientError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// A server to connect to.
struct Endpoint {
  std::string host;
  std::uint16_t port = 0;
  std::string to_string() const { return host + ":" + std::to_string(port); }
};
// "host:port[,host:port...]"; throws lf::Error naming the bad entry.
std::vector<Endpoint> parse_endpoints(const std::string& text);

// What a Connection does when its connection is lost.
struct ReconnectPolicy {
  int max_attempts = 0;  // attempts per loss; 0: a loss fails every request in flight
  std::chrono::milliseconds initial_delay{100};  // before the first attempt
  std::chrono::milliseconds max_delay{2000};     // the delay doubles per attempt up to this
  double jitter = 0.5;  // each delay is drawn uniformly from [(1 - jitter) d, d]
  // The delay before attempt k (1-based), before jitter: min(max, initial * 2^(k - 1)).
  std::chrono::milliseconds delay(int attempt) const;
};

// TLS for a client's connections (docs/security.md): the CA file that signs the servers'
// certificates (empty: the system's CAs), and for servers that ask for one (mutual TLS) a client
// certificate and its key. The server's certificate must name the host connected to (DNS name
// or IP address).
struct TlsOptions {
  std::filesystem::path ca_file, certificate_file, key_file;
};
// A context for `options`, shared by many connections (TLS 1.2 and later); throws lf::Error
// naming a file it cannot load.
std::shared_ptr<boost::asio::ssl::context> make_tls_context(const TlsOptions& options);

struct Reply {
  protocol::FrameHeader header;
  std::vector<std::uint8_t> payload;
  protocol::Message message;  // spans point into payload, which moves with the Reply
  std::size_t wire_bytes() const { return protocol::kHeaderBytes + payload.size(); }
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  using Clock = std::chrono::steady_clock;

  explicit Connection(boost::asio::io_context& io);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Connects, sends HELLO and waits for WELCOME; throws ClientError (an ERROR reply, e.g. a bad
  // token or a busy server, becomes a kConnect error with the server's message). A lost
  // connection is not re-established.
  boost::asio::awaitable<protocol::Welcome> open(const std::string& host, std::uint16_t port,
                                                 std::string client_name, std::string token,
                                                 std::chrono::milliseconds timeout);
  // The same over a list of servers: the first that answers, trying each once in order. A lost
  // connection is re-established by `policy`, each attempt with the next server of the list
  // (bounded by `timeout` for its connect and handshake).
  boost::asio::awaitable<protocol::Welcome> open(std::vector<Endpoint> servers,
                                                 std::string client_name, std::string token,
                                                 std::chrono::milliseconds timeout,
                                                 ReconnectPolicy policy);

  // Speaks TLS with `context` from the next open (and every reconnect) on; null: plain TCP.
  void use_tls(std::shared_ptr<boost::asio::ssl::context> context) {
    tls_context_ = std::move(context);
  }
  const std::shared_ptr<boost::asio::ssl::context>& tls_context() const { return tls_context_; }

  // Queues a request; returns its id. Replies are kept until receive() takes them.
  std::uint32_t send(const protocol::Message& request, std::uint16_t flags = 0);
  // The next reply to request `id`; throws ClientError on timeout, a lost connection that could
  // not be re-established (kClosed), or a stream cut by a reconnect (kInterrupted).
  boost::asio::awaitable<Reply> receive(std::uint32_t id, std::chrono::milliseconds timeout);
  // Drops what is left for `id` (replies that arrive later are discarded).
  void forget(std::uint32_t id);
  bool has_reply(std::uint32_t id) const;
  // The next reply to `id` when has_reply(id); throws ClientError otherwise.
  Reply take(std::uint32_t id);

  void close();
  bool is_open() const { return open_ && !failed_; }

  std::uint64_t bytes_received() const { return bytes_received_; }
  std::uint64_t bytes_sent() const { return bytes_sent_; }
  // Lost connections re-established, and requests sent again after them.
  int reconnects() const { return reconnects_; }
  std::uint64_t retried_requests() const { return retried_; }
  // The server connected to now.
  const Endpoint& server() const { return servers_[current_]; }
  // How it was opened, for connections to the same service (a partitioned dataset's holders).
  boost::asio::io_context& io() const { return io_; }
  const std::string& client_name() const { return client_name_; }
  const std::string& token() const { return token_; }
  std::chrono::milliseconds timeout() const { return timeout_; }
  const ReconnectPolicy& policy() const { return policy_; }

 private:
  struct Pending {
    std::deque<Reply> replies;
    boost::asio::steady_timer* waiter = nullptr;
    std::vector<std::uint8_t> request;  // its frame, to send again after a reconnect
    bool stream = false;       // answered by several replies (GET_DATASET, CREATE_ROOM, JOIN_ROOM)
    bool done = false;         // its last reply has arrived
    bool cut = false;          // its stream was cut by a reconnect
    std::size_t received = 0;  // replies arrived
  };
  // Connects the socket to `server` and handshakes, all within `timeout`.
  boost::asio::awaitable<protocol::Welcome> connect(const Endpoint& server,
                                                    std::chrono::milliseconds timeout);
  void start_loops();
  boost::asio::awaitable<void> read_loop(std::shared_ptr<Connection>, std::uint64_t generation);
  boost::asio::awaitable<void> write_loop(std::shared_ptr<Connection>, std::uint64_t generation);
  boost::asio::awaitable<void> reconnect(std::shared_ptr<Connection>, std::string why);
  // Files one received frame under its request; false when the connection failed on it.
  bool take_reply(const protocol::FrameHeader& header, std::span<const std::uint8_t> payload,
                  std::uint64_t generation);
  // The socket of `generation` is gone: reconnect if the policy allows, else fail.
  void lost(const std::string& why, std::uint64_t generation);
  void drop_socket();
  void fail(const std::string& why);

  using TlsStream = boost::asio::ssl::stream<boost::asio::ip::tcp::socket>;
  // The socket connected now: the plain one, or the one under TLS.
  boost::asio::ip::tcp::socket& socket() { return tls_ ? tls_->next_layer() : socket_; }

  boost::asio::io_context& io_;
  boost::asio::ip::tcp::socket socket_;  // without TLS
  std::shared_ptr<boost::asio::ssl::context> tls_context_;
  // With TLS, the stream of the socket connected now; the loops of a socket hold it while they
  // run, so that a reconnect's new stream does not pull an old one from under their operations.
  std::shared_ptr<TlsStream> tls_;
  boost::asio::steady_timer writer_wake_;
  boost::asio::steady_timer reconnect_pause_;  // close() ends a reconnect's wait at once
  std::deque<std::vector<std::uint8_t>> out_;
  std::unordered_map<std::uint32_t, Pending> pending_;
  std::uint32_t next_id_ = 1;
  bool open_ = false;       // opened and not closed by its owner
  bool connected_ = false;  // a socket that carries requests
  bool failed_ = false;
  std::uint64_t generation_ = 0;  // of the socket: loops of an older one stop
  std::string failure_;
  std::uint64_t bytes_received_ = 0, bytes_sent_ = 0;
  std::vector<Endpoint> servers_{Endpoint{}};
  std::size_t current_ = 0;
  std::string client_name_, token_;
  std::chrono::milliseconds timeout_{10000};
  ReconnectPolicy policy_;
  int reconnects_ = 0;
  std::uint64_t retried_ = 0;
};

}  // namespace lf::client
