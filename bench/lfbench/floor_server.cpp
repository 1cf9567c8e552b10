// `lfbench floor-server`: the least a server can do to answer the fetch load, so that the fetch
// table can say how far lfserver and nginx are from what this machine allows. It speaks just
// enough of the protocol for lfbench's fetch client: WELCOME to HELLO, and to every other frame
// one IMAGE reply of a fixed size, prepared once, with the request's id patched in. No dataset,
// no checks, no timers, one thread. Two ways to wait:
//   epoll    edge-triggered, the way nginx reads: a read that returns less than it asked for
//            means the socket is drained, so no read ends in EAGAIN; all of one read's replies
//            in one send;
//   io_uring (built where liburing is) a receive always queued in the ring per connection,
//            sends submitted with it, one io_uring_enter per wake-up.
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#ifdef LF_HAVE_LIBURING
#include <liburing.h>
#endif

#include <array>
#include <boost/program_options.hpp>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <unordered_map>
#include <vector>

#include "cli/cli.h"
#include "common/error.h"
#include "common/file_io.h"
#include "lfbench/commands.h"
#include "protocol/frame_reader.h"
#include "protocol/messages.h"

namespace lf::lfbench {

namespace po = boost::program_options;
namespace fs = std::filesystem;
namespace proto = protocol;

namespace {

[[noreturn]] void fail(const std::string& what) {
  throw Error(what + ": " + std::system_category().message(errno));
}

// The replies, encoded once; answer() patches the request id into a copy at the end of `out`.
struct Replies {
  std::vector<std::uint8_t> welcome, image;

  explicit Replies(std::size_t image_bytes) {
    welcome = proto::encode_frame(0, proto::Welcome{proto::kVersion, 0, 1 << 20, 1024, "floor"});
    const std::vector<std::uint8_t> data(image_bytes, 0x5a);
    proto::ImageData reply;
    reply.rect = {0, 0, 64, 64};
    reply.encoding = proto::ImageEncoding::kJpeg;
    reply.data = data;
    image = proto::encode_frame(0, reply);
  }

  // Every complete frame in `reader` answered into `out`; false on a frame it cannot go on from.
  bool answer(proto::FrameReader& reader, std::vector<std::uint8_t>& out) const {
    proto::FrameHeader header;
    while (true) {
      const proto::HeaderStatus status = reader.next(header);
      if (status == proto::HeaderStatus::kNeedMore) return true;
      if (status != proto::HeaderStatus::kOk) return false;
      const std::vector<std::uint8_t>& reply = header.type == proto::Hello::kType ? welcome : image;
      const std::size_t at = out.size();
      out.insert(out.end(), reply.begin(), reply.end());
      std::memcpy(out.data() + at + 8, &header.request_id, 4);  // little-endian, as the wire
    }
  }
};

int listen_on_loopback(std::uint16_t& port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) fail("socket");
  const int on = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) fail("bind");
  if (::listen(fd, 4096) != 0) fail("listen");
  socklen_t length = sizeof address;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  port = ntohs(address.sin_port);
  return fd;
}

void set_no_delay(int fd) {
  const int on = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof on);
}

// ---- epoll -----------------------------------------------------------------------------------

struct EpollConnection {
  int fd = -1;
  proto::FrameReader reader{1 << 20, 64 * 1024};
  std::vector<std::uint8_t> out;  // replies not yet sent
  std::size_t out_sent = 0;
  bool writable_wanted = false;
};

// Sends what is pending; false when the connection is gone.
bool flush(EpollConnection& c, int epoll_fd) {
  while (c.out_sent < c.out.size()) {
    const ssize_t n =
        ::send(c.fd, c.out.data() + c.out_sent, c.out.size() - c.out_sent, MSG_NOSIGNAL);
    if (n > 0) {
      c.out_sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EAGAIN) {
      if (!c.writable_wanted) {
        epoll_event ev{EPOLLIN | EPOLLOUT | EPOLLET, {.ptr = &c}};
        ::epoll_ctl(epoll_fd, EPOLL_CTL_MOD, c.fd, &ev);
        c.writable_wanted = true;
      }
      return true;
    }
    return false;
  }
  c.out.clear();
  c.out_sent = 0;
  return true;
}

// Reads until the socket is drained (a short read), answering as it goes; false when the
// connection is gone.
bool read_and_answer(EpollConnection& c, const Replies& replies, int epoll_fd) {
  while (true) {
    const std::span<std::uint8_t> space = c.reader.space();
    const ssize_t n = ::recv(c.fd, space.data(), space.size(), 0);
    if (n == 0) return false;
    if (n < 0) return errno == EAGAIN;
    c.reader.filled(static_cast<std::size_t>(n));
    if (!replies.answer(c.reader, c.out)) return false;
    if (static_cast<std::size_t>(n) < space.size()) break;
  }
  return flush(c, epoll_fd);
}

[[noreturn]] void serve_epoll(int listener, const Replies& replies) {
  const int epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (epoll_fd < 0) fail("epoll_create1");
  epoll_event listen_event{EPOLLIN, {.ptr = nullptr}};
  ::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, listener, &listen_event);
  std::unordered_map<int, std::unique_ptr<EpollConnection>> connections;
  std::array<epoll_event, 256> events;
  while (true) {
    const int ready = ::epoll_wait(epoll_fd, events.data(), events.size(), -1);
    if (ready < 0 && errno != EINTR) fail("epoll_wait");
    for (int i = 0; i < ready; ++i) {
      if (events[i].data.ptr == nullptr) {
        int fd;
        while ((fd = ::accept4(listener, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC)) >= 0) {
          set_no_delay(fd);
          auto c = std::make_unique<EpollConnection>();
          c->fd = fd;
          epoll_event ev{EPOLLIN | EPOLLET, {.ptr = c.get()}};
          ::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &ev);
          connections[fd] = std::move(c);
        }
        continue;
      }
      auto& c = *static_cast<EpollConnection*>(events[i].data.ptr);
      bool alive = (events[i].events & (EPOLLERR | EPOLLHUP)) == 0;
      if (alive && (events[i].events & EPOLLOUT) != 0) alive = flush(c, epoll_fd);
      if (alive && (events[i].events & EPOLLIN) != 0) alive = read_and_answer(c, replies, epoll_fd);
      if (!alive) {
        ::close(c.fd);
        connections.erase(c.fd);
      }
    }
  }
}

// ---- io_uring --------------------------------------------------------------------------------

#ifdef LF_HAVE_LIBURING

struct UringConnection {
  int fd = -1;
  proto::FrameReader reader{1 << 20, 64 * 1024};
  std::vector<std::uint8_t> sending, pending;  // the send in the ring; replies after it
  std::size_t sent = 0;
  bool send_queued = false;
  int in_ring = 0;  // operations submitted and not yet completed
};

// user_data: the connection's address with the operation in its low bits.
enum Op : std::uintptr_t { kAccept = 0, kRecv = 1, kSend = 2 };

io_uring_sqe* next_sqe(io_uring& ring) {
  io_uring_sqe* sqe = io_uring_get_sqe(&ring);
  if (sqe == nullptr) {
    io_uring_submit(&ring);
    sqe = io_uring_get_sqe(&ring);
  }
  return sqe;
}

void queue_recv(io_uring& ring, UringConnection& c) {
  const std::span<std::uint8_t> space = c.reader.space();
  io_uring_sqe* sqe = next_sqe(ring);
  io_uring_prep_recv(sqe, c.fd, space.data(), space.size(), 0);
  io_uring_sqe_set_data64(sqe, reinterpret_cast<std::uintptr_t>(&c) | kRecv);
  ++c.in_ring;
}

void queue_send(io_uring& ring, UringConnection& c) {
  if (c.send_queued) return;
  if (c.sent == c.sending.size()) {
    if (c.pending.empty()) return;
    c.sending.swap(c.pending);
    c.pending.clear();
    c.sent = 0;
  }
  io_uring_sqe* sqe = next_sqe(ring);
  io_uring_prep_send(sqe, c.fd, c.sending.data() + c.sent, c.sending.size() - c.sent, MSG_NOSIGNAL);
  io_uring_sqe_set_data64(sqe, reinterpret_cast<std::uintptr_t>(&c) | kSend);
  c.send_queued = true;
  ++c.in_ring;
}

[[noreturn]] void serve_uring(int listener, const Replies& replies) {
  io_uring ring;
  if (const int e = io_uring_queue_init(4096, &ring, 0); e < 0) {
    errno = -e;
    fail("io_uring_queue_init");
  }
  std::unordered_map<UringConnection*, std::unique_ptr<UringConnection>> connections;
  const auto queue_accept = [&] {
    io_uring_sqe* sqe = next_sqe(ring);
    io_uring_prep_accept(sqe, listener, nullptr, nullptr, SOCK_CLOEXEC);
    io_uring_sqe_set_data64(sqe, kAccept);
  };
  queue_accept();
  while (true) {
    io_uring_submit_and_wait(&ring, 1);
    io_uring_cqe* cqe;
    unsigned head, seen = 0;
    io_uring_for_each_cqe(&ring, head, cqe) {
      ++seen;
      const std::uint64_t data = io_uring_cqe_get_data64(cqe);
      const int result = cqe->res;
      if (data == kAccept) {
        if (result >= 0) {
          set_no_delay(result);
          auto c = std::make_unique<UringConnection>();
          c->fd = result;
          queue_recv(ring, *c);
          connections[c.get()] = std::move(c);
        }
        queue_accept();
        continue;
      }
      auto& c = *reinterpret_cast<UringConnection*>(data & ~std::uint64_t{3});
      --c.in_ring;
      const bool is_send = (data & 3) == kSend;
      if (is_send) c.send_queued = false;
      if (c.fd >= 0 && result > 0) {
        if (is_send) {
          c.sent += static_cast<std::size_t>(result);
          queue_send(ring, c);
        } else {
          c.reader.filled(static_cast<std::size_t>(result));
          if (replies.answer(c.reader, c.pending)) {
            queue_send(ring, c);
            queue_recv(ring, c);
          } else {  // a frame it cannot go on from
            ::shutdown(c.fd, SHUT_RDWR);
            ::close(c.fd);
            c.fd = -1;
          }
        }
      } else if (c.fd >= 0) {
        // Closed, reset or failed: the shutdown ends the other operation in the ring.
        ::shutdown(c.fd, SHUT_RDWR);
        ::close(c.fd);
        c.fd = -1;
      }
      if (c.fd < 0 && c.in_ring == 0) connections.erase(&c);
    }
    io_uring_cq_advance(&ring, seen);
  }
}

#endif

}  // namespace

bool floor_server_has_io_uring() {
#ifdef LF_HAVE_LIBURING
  return true;
#else
  return false;
#endif
}

int floor_server(int argc, const char* const* argv) {
  return cli::run("lfbench floor-server", [&] {
    po::options_description options(
        "lfbench floor-server [options]\n\n"
        "The least server the fetch load can run against, for 'lfbench server --tables fetch':\n"
        "WELCOME to HELLO, one prepared IMAGE reply to every other frame. Not a server to use.\n\n"
        "options");
    options.add_options()("help,h", "show this help")(
        "port-file", po::value<std::string>()->required(),
        "file to write the listening port to (the port is chosen by the system)")(
        "reply-bytes", po::value<std::size_t>()->default_value(2270),
        "bytes of image data in every IMAGE reply")(
        "io", po::value<std::string>()->default_value("epoll"),
        floor_server_has_io_uring()
            ? "how to wait: epoll or io_uring"
            : "how to wait: epoll (io_uring: not in this build, made without liburing)");
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm)) return 0;
    const std::string io = vm["io"].as<std::string>();
    if (io != "epoll" && io != "io_uring")
      throw cli::UsageError("--io must be epoll or io_uring, not '" + io + "'");
    if (io == "io_uring" && !floor_server_has_io_uring())
      throw cli::UsageError("--io io_uring: this lfbench was built without liburing");
    const Replies replies(vm["reply-bytes"].as<std::size_t>());
    std::uint16_t port = 0;
    const int listener = listen_on_loopback(port);
    write_file_atomic(fs::path(vm["port-file"].as<std::string>()), std::to_string(port));
#ifdef LF_HAVE_LIBURING
    if (io == "io_uring") serve_uring(listener, replies);
#endif
    serve_epoll(listener, replies);
  });
}

}  // namespace lf::lfbench
